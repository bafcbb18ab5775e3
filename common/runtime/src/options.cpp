// The options' network settings, and the wall clock the headers are stamped with.
#include "tandem/runtime/options.hpp"

#include <time.h>

#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "tandem/config/config.hpp"

namespace tandem::runtime {

int64_t wall_clock_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// ------------------------------------------------------------------ network

namespace {
std::string env_or_empty(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

std::vector<std::string> split_peers(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    const auto first = item.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    out.push_back(item.substr(first, item.find_last_not_of(" \t") - first + 1));
  }
  return out;
}
}  // namespace

NetworkSettings resolve_network(const ServiceOptions& o) {
  NetworkSettings n;
  const bool from_option = !o.network_profile.empty();
  n.profile = from_option ? o.network_profile : env_or_empty("TANDEM_NETWORK_PROFILE");
  const std::string profile_source = from_option ? "--network-profile" : "TANDEM_NETWORK_PROFILE";
  if (n.profile.empty()) n.profile = "localhost";
  if (n.profile != "localhost" && n.profile != "lan") {
    throw std::invalid_argument(profile_source + " '" + n.profile + "': expected localhost or lan");
  }
  // Two layers, the environment (a container's) below the options: in each, a file gives
  // both values and an explicit interface or peer list overrides the file's.
  const std::string env_file = env_or_empty("TANDEM_LAN_CONFIG");
  const std::string env_interface = env_or_empty("TANDEM_LAN_INTERFACE");
  const std::vector<std::string> env_peers = split_peers(env_or_empty("TANDEM_LAN_PEERS"));
  std::vector<std::string> option_peers;
  for (const auto& p : o.lan_peers) {
    for (auto& q : split_peers(p)) option_peers.push_back(q);
  }
  if (n.profile == "localhost") {
    const char* given = !o.lan_config_file.empty() ? "--lan-config"
                        : !o.lan_interface.empty() ? "--lan-interface"
                        : !option_peers.empty()    ? "--lan-peers"
                        : !env_file.empty()        ? "TANDEM_LAN_CONFIG"
                        : !env_interface.empty()   ? "TANDEM_LAN_INTERFACE"
                        : !env_peers.empty()       ? "TANDEM_LAN_PEERS"
                                                   : nullptr;
    if (given) {
      throw std::invalid_argument(std::string(given) + " is set but the network profile is localhost: expected "
                                  "--network-profile lan (or no lan settings)");
    }
    return n;
  }
  const auto layer = [&n](const std::string& file, const std::string& interface, const std::vector<std::string>& peers) {
    if (!file.empty()) {
      const config::LanConfig c = config::load_lan_config(file);
      n.lan_interface = c.interface;
      n.lan_peers = c.peers;
    }
    if (!interface.empty()) n.lan_interface = interface;
    if (!peers.empty()) n.lan_peers = peers;
  };
  layer(env_file, env_interface, env_peers);
  layer(o.lan_config_file, o.lan_interface, option_peers);
  if (n.lan_interface.empty()) {
    // Picking "the first interface that is up" could put a flight on the wrong network.
    throw std::invalid_argument("--network-profile lan needs an interface: expected --lan-interface NAME|ADDRESS, "
                                "or a --lan-config file with 'interface:'");
  }
  return n;
}

std::string NetworkSettings::describe() const {
  if (profile == "localhost") return "localhost";
  std::string text = "lan on " + lan_interface;
  if (lan_peers.empty()) return text + ", multicast discovery";
  text += ", peers";
  for (const auto& p : lan_peers) text += " " + p;
  return text;
}

bool restarted_by_runner() {
  const char* count = std::getenv("TANDEM_RESTART_COUNT");
  return count && *count && std::string(count) != "0";
}

}  // namespace tandem::runtime
