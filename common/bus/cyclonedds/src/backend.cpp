// The Cyclone DDS backend: plugin entry point, domains and participants.
#include <dds/version.h>
#include <dlfcn.h>
#include <unistd.h>

#include <climits>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "cyclone_backend.hpp"
#include "tandem/bus/enclave_files.hpp"

namespace tandem::bus::cyclonedds {

void fail(const std::string& what, dds_return_t rc) {
  throw BusError(what + ": " + dds_strretcode(rc));
}

// ---------------------------------------------------------------------------------------------
// Domains. Cyclone has one configuration per domain instance in a process: the first
// participant on a domain id creates it with its configuration, later ones on the same id join
// it (and get that configuration, whatever they asked for).

namespace {

struct DomainEntry {
  dds_entity_t handle = 0;   // 0: the domain existed before us and is not ours to delete
  int users = 0;
};

std::mutex& domain_mutex() {
  static std::mutex m;
  return m;
}

std::map<int, DomainEntry>& domains() {
  static std::map<int, DomainEntry> d;
  return d;
}

}  // namespace

dds_entity_t acquire_domain(int domain_id, const std::string& xml, const std::string& source) {
  std::lock_guard lock(domain_mutex());
  auto& entry = domains()[domain_id];
  if (entry.users == 0) {
    const dds_entity_t handle = dds_create_domain(static_cast<dds_domainid_t>(domain_id), xml.c_str());
    if (handle == DDS_RETCODE_PRECONDITION_NOT_MET) {
      entry.handle = 0;
    } else if (handle < 0) {
      domains().erase(domain_id);
      throw BusError("Cyclone DDS rejected the configuration from " + source + " for domain " +
                     std::to_string(domain_id) + ": " + dds_strretcode(handle) +
                     " (Cyclone logs the offending element on stderr)");
    } else {
      entry.handle = handle;
    }
  }
  ++entry.users;
  return entry.handle;
}

void release_domain(int domain_id) {
  std::lock_guard lock(domain_mutex());
  auto it = domains().find(domain_id);
  if (it == domains().end()) return;
  if (--it->second.users > 0) return;
  if (it->second.handle > 0) dds_delete(it->second.handle);
  domains().erase(it);
}

// ---------------------------------------------------------------------------------------------

ParticipantCore::~ParticipantCore() {
  // Deletes the topics (and anything else left) with it.
  dds_delete(participant_);
  release_domain(domain_id_);
}

dds_entity_t ParticipantCore::topic(const std::string& name, const CycloneType& type) {
  std::lock_guard lock(mutex_);
  const auto key = std::make_pair(name, std::string(type.type_name));
  if (auto it = topics_.find(key); it != topics_.end()) return it->second;
  // The name was checked by the bus (check_endpoint: Cyclone's rule, which Fast DDS's is laxer
  // than), since Cyclone only answers "bad parameter".
  const dds_entity_t t = dds_create_topic(participant_, type.desc, name.c_str(), nullptr, nullptr);
  if (t == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) {
    fail("cannot create topic '" + name + "' on participant '" + name_ + "'" + security_hint_, t);
  }
  if (t < 0) {
    fail("cannot create topic '" + name + "' of type " + type.type_name + " on participant '" + name_ +
             "' (a topic name carries one type)",
         t);
  }
  topics_.emplace(key, t);
  return t;
}

namespace {

std::string host_name() {
  char buf[HOST_NAME_MAX + 1] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

class CycloneParticipant final : public RawParticipant {
 public:
  explicit CycloneParticipant(std::shared_ptr<ParticipantCore> core) : core_(std::move(core)) {}

  std::unique_ptr<RawWriter> create_writer(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return make_writer(core_, topic, lookup(type_name, topic), qos);
  }
  std::unique_ptr<RawReader> create_reader(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return make_reader(core_, topic, lookup(type_name, topic), qos);
  }
  // Asked of the participant itself: the authentication plugin replaces the GUID prefix of a
  // participant it validated with one derived from its certificate, whose first bit is 1
  // (DDS Security 1.1, 9.3.3); Cyclone's own prefixes start with its vendor id 0x01 0x10.
  bool security_active() const override {
    dds_guid_t guid{};
    if (dds_get_guid(core_->participant(), &guid) != DDS_RETCODE_OK) return false;
    return (guid.v[0] & 0x80) != 0;
  }

  DiscoverySnapshot discovery() override {
    std::lock_guard lock(discovery_mutex_);
    // Created on first use: Cyclone's built-in topics hold what is already known.
    if (!discovery_) discovery_ = std::make_unique<DiscoveryReaders>(core_->participant());
    return discovery_->snapshot();
  }

 private:
  static const CycloneType& lookup(const std::string& type_name, const std::string& topic) {
    const CycloneType* type = find_type(type_name);
    if (!type) {
      throw BusError("topic '" + topic + "': unknown message type '" + type_name +
                     "': expected one of the IDL types (" + known_type_names() + ")");
    }
    return *type;
  }

  std::shared_ptr<ParticipantCore> core_;
  std::mutex discovery_mutex_;
  // Declared after core_, so deleted before the participant.
  std::unique_ptr<DiscoveryReaders> discovery_;
};

// Debian ships the security plugins in a directory of their own beside libddsc, which is not
// on the loader's path: find them from where libddsc itself was loaded.
std::string security_plugin(const std::string& stem) {
  Dl_info info{};
  std::filesystem::path dir = "/usr/lib";
  if (dladdr(reinterpret_cast<void*>(&dds_create_participant), &info) && info.dli_fname) {
    dir = std::filesystem::path(info.dli_fname).parent_path();
  }
  const std::string file = "lib" + stem + ".so";
  for (const auto& candidate : {dir / "libddsc0debian" / file, dir / file}) {
    if (std::filesystem::exists(candidate)) return candidate.string();
  }
  throw BusError("DDS Security was asked for but the Cyclone DDS security plugin " + file +
                 " is not installed (looked in " + (dir / "libddsc0debian").string() + " and " +
                 dir.string() + "): expected the libddsc0debian package");
}

// The DDS Security plugins and the enclave's files (docs/security.md), as participant QoS
// properties: per participant, whatever configuration the domain was created with.
void add_security_properties(dds_qos_t* qos, const std::string& dir) {
  auto file = [&dir](const char* name) { return "file:" + dir + "/" + name; };
  const std::pair<std::string, std::string> props[] = {
      {"dds.sec.auth.library.path", security_plugin("dds_security_auth")},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.crypto.library.path", security_plugin("dds_security_crypto")},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
      {"dds.sec.access.library.path", security_plugin("dds_security_ac")},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.auth.identity_ca", file(enclave::identity_ca)},
      {"dds.sec.auth.identity_certificate", file(enclave::identity_certificate)},
      {"dds.sec.auth.private_key", file(enclave::private_key)},
      {"dds.sec.access.permissions_ca", file(enclave::permissions_ca)},
      {"dds.sec.access.governance", file(enclave::governance)},
      {"dds.sec.access.permissions", file(enclave::permissions)},
  };
  for (const auto& [name, value] : props) dds_qset_prop(qos, name.c_str(), value.c_str());
}

class CycloneBackend final : public Backend {
 public:
  std::string vendor() const override { return "cyclonedds"; }
  std::string library_version() const override { return std::string("Cyclone DDS ") + DDS_VERSION; }

  std::unique_ptr<RawParticipant> create_participant(const ParticipantConfig& config) override {
    const int domain_id = config.domain_id;
    // 232 is the highest id whose ports fit the default port mapping (7400 + 250 * id + ...).
    if (domain_id < 0 || domain_id > 232) {
      throw BusError("domain_id " + std::to_string(domain_id) + ": expected 0..232");
    }
    std::string source;
    const std::string xml = build_config_xml(config, domain_id, &source);
    acquire_domain(domain_id, xml, source);

    dds_qos_t* qos = dds_create_qos();
    if (!config.name.empty()) dds_qset_entity_name(qos, config.name.c_str());
    // Read back by the monitor from the DCPSParticipant built-in topic, on either vendor.
    const std::string user_data = "tandem;name=" + config.name + ";pid=" + std::to_string(getpid()) +
                                  ";host=" + host_name() + ";vendor=cyclonedds";
    dds_qset_userdata(qos, user_data.data(), user_data.size());
    if (!config.security_dir.empty()) {
      try {
        add_security_properties(qos, config.security_dir);
      } catch (...) {
        dds_delete_qos(qos);
        release_domain(domain_id);
        throw;
      }
    }
    const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain_id), qos, nullptr);
    dds_delete_qos(qos);
    if (participant < 0) {
      release_domain(domain_id);
      fail("cannot create the Cyclone DDS participant '" + config.name + "' on domain " +
               std::to_string(domain_id) +
               (config.security_dir.empty()
                    ? std::string()
                    : " with DDS Security from " + config.security_dir +
                          " (the security plugins refused the identity, governance or "
                          "permissions; Cyclone says why on stderr above)"),
           participant);
    }
    return std::make_unique<CycloneParticipant>(
        std::make_shared<ParticipantCore>(
            participant, domain_id, config.name,
            config.security_dir.empty()
                ? std::string()
                : "; DDS Security is on: does the grant in " + config.security_dir +
                      "/permissions.xml allow this topic? (the keystore grants what the service's "
                      "x-tandem block in the compose file lists)"));
  }
};

}  // namespace

}  // namespace tandem::bus::cyclonedds

extern "C" __attribute__((visibility("default"))) tandem::bus::Backend* tandem_bus_create_backend() {
  return new tandem::bus::cyclonedds::CycloneBackend();
}
