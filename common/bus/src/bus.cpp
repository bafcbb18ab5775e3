// Vendor selection and backend plugin loading.
#include "tandem/bus/bus.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <regex>

#include "tandem/bus/security.hpp"

namespace tandem::bus {

Vendor parse_vendor(std::string_view name) {
  if (name == "fastdds") return Vendor::fastdds;
  if (name == "cyclonedds") return Vendor::cyclonedds;
  throw BusError("unknown DDS vendor '" + std::string(name) + "': expected fastdds or cyclonedds");
}

std::string_view to_string(Vendor vendor) {
  return vendor == Vendor::fastdds ? "fastdds" : "cyclonedds";
}

Vendor resolve_vendor(const std::optional<std::string>& flag) {
  if (flag && !flag->empty()) return parse_vendor(*flag);
  if (const char* env = std::getenv("TANDEM_DDS"); env && *env) {
    try {
      return parse_vendor(env);
    } catch (const BusError& e) {
      throw BusError(std::string("TANDEM_DDS: ") + e.what());
    }
  }
  return Vendor::cyclonedds;
}

int resolve_domain_id(int fallback) {
  const char* env = std::getenv("TANDEM_DOMAIN_ID");
  if (!env || !*env) return fallback;
  char* end = nullptr;
  const long id = std::strtol(env, &end, 10);
  if (*end != '\0' || id < 0 || id > 232) {
    throw BusError(std::string("TANDEM_DOMAIN_ID: value '") + env +
                   "' is not a DDS domain id: expected an integer in 0..232");
  }
  return static_cast<int>(id);
}

namespace {

std::filesystem::path plugin_directory() {
  if (const char* env = std::getenv("TANDEM_BUS_PLUGIN_DIR"); env && *env) return env;
  // Beside libtandem_bus.so itself.
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&plugin_directory), &info) && info.dli_fname) {
    return std::filesystem::path(info.dli_fname).parent_path();
  }
  return ".";
}

std::shared_ptr<Backend> load_backend(Vendor vendor) {
  static std::mutex mutex;
  static std::map<Vendor, std::shared_ptr<Backend>> loaded;
  std::lock_guard lock(mutex);
  if (auto it = loaded.find(vendor); it != loaded.end()) return it->second;

  const auto path = plugin_directory() / ("libtandem_bus_" + std::string(to_string(vendor)) + ".so");
  // RTLD_LOCAL keeps each vendor's symbols to itself; the plugin is never unloaded.
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    throw BusError("cannot load the " + std::string(to_string(vendor)) + " bus backend " +
                   path.string() + ": " + dlerror());
  }
  using Factory = Backend* (*)();
  auto factory = reinterpret_cast<Factory>(dlsym(handle, "tandem_bus_create_backend"));
  if (!factory) {
    throw BusError(path.string() + " is not a Tandem bus backend: no tandem_bus_create_backend");
  }
  std::shared_ptr<Backend> backend(factory());
  loaded[vendor] = backend;
  return backend;
}

}  // namespace

namespace {

// Security asked for: the enclave must be complete, the vendor must accept it, and then
// security must really be on in the participant it created. Never silently off.
std::unique_ptr<RawParticipant> create_secure(Backend& backend, Vendor vendor, ParticipantConfig config) {
  config.security_dir = std::filesystem::absolute(config.security_dir).lexically_normal().string();
  check_enclave(config.security_dir);
  const std::string who = std::string(to_string(vendor)) + " participant '" + config.name + "'";
  std::unique_ptr<RawParticipant> raw;
  try {
    raw = backend.create_participant(config);
  } catch (const BusError& e) {
    // The vendor's reason is a log line at best; the keystore tool reads the certificates and
    // the grant and says which one is out of date or from another keystore.
    throw BusError("DDS Security refused the " + who + " [" + e.what() + "]: 'tandem keystore check " +
                   config.security_dir + "' says what is wrong with the enclave");
  }
  if (!raw) throw BusError("the " + std::string(to_string(vendor)) + " backend returned no participant");
  if (!raw->security_active()) {
    throw BusError("DDS Security was asked for (" + config.security_dir + ") but is not active on the " + who +
                   ": refusing to run without it");
  }
  return raw;
}

}  // namespace

void check_endpoint(const std::string& topic, const Qos& qos) {
  static const std::regex valid_name("[A-Za-z_/][A-Za-z0-9_/]*");
  if (!std::regex_match(topic, valid_name)) {
    throw BusError("topic name '" + topic +
                   "' is not valid on both vendors: expected letters, digits, '_' and '/' only, "
                   "not starting with a digit (e.g. tandem/ft_raw)");
  }
  if (qos.history_depth < 1) {
    throw BusError("topic '" + topic + "': history_depth is " + std::to_string(qos.history_depth) +
                   ": expected at least 1 (the samples kept)");
  }
}

void Participant::claim_topic(const std::string& topic, const char* type_name, const Qos& qos) {
  check_endpoint(topic, qos);
  const auto [it, inserted] = topic_types_.emplace(topic, type_name);
  if (!inserted && it->second != type_name) {
    throw BusError("topic '" + topic + "' carries " + it->second + " on this participant: a " + type_name +
                   " endpoint on it is refused (a topic name carries one type)");
  }
}

Participant Participant::create(Vendor vendor, const ParticipantConfig& config) {
  if (config.transport != "udp" && config.transport != "shm") {
    throw BusError("transport '" + config.transport + "': expected udp or shm");
  }
  // Discovery peers: addresses, which both vendors take (Cyclone DDS would also resolve a host
  // name, Fast DDS would not; a name would also ask a DNS server off this machine).
  static const std::regex ipv4("(25[0-5]|2[0-4][0-9]|1?[0-9]?[0-9])(\\.(25[0-5]|2[0-4][0-9]|1?[0-9]?[0-9])){3}");
  for (const auto& peer : config.lan_peers) {
    if (!std::regex_match(peer, ipv4)) {
      throw BusError("lan_peers: '" + peer + "' is not an IPv4 address: expected addresses like 192.168.1.20");
    }
  }
  if (config.participant_lease_ms < 0) {
    throw BusError("participant_lease_ms " + std::to_string(config.participant_lease_ms) +
                   ": expected 0 (the profile's) or a lease > 0 ms");
  }
  auto backend = load_backend(vendor);
  auto raw = config.security_dir.empty() ? backend->create_participant(config)
                                         : create_secure(*backend, vendor, config);
  if (!raw) throw BusError("the " + std::string(to_string(vendor)) + " backend returned no participant");
  return Participant(vendor, std::move(backend), std::move(raw));
}

std::string Participant::library_version() const { return backend_->library_version(); }

}  // namespace tandem::bus
