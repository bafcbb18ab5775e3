// A service's options (the command line every service shares) and what they resolve to: the
// network settings; the errors a service's main turns into exit codes (service.hpp).
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tandem/msg/enums.hpp"

namespace tandem::runtime {

/// No peer appeared on an endpoint in time: exit code 3.
class PeerTimeout : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Heartbeat.state values: the IDL's tandem::ServiceState.
using ServiceState = msg::ServiceState;

int64_t wall_clock_ns();

struct ServiceOptions {
  std::optional<std::string> dds;
  std::string params_file;
  std::vector<std::string> sets;
  std::string mode = "lockstep";
  std::string log_level = "warn";
  std::string name;                     // defaults to the service's name
  double peer_timeout_s = 30.0;
  bool check = false;                   // --check: resolve and validate the setup, then exit
  /// Empty: $TANDEM_NETWORK_PROFILE, else "localhost". The lan settings come from
  /// --lan-config FILE and --lan-interface / --lan-peers (which override the file's), else
  /// from $TANDEM_LAN_CONFIG, $TANDEM_LAN_INTERFACE, $TANDEM_LAN_PEERS (comma-separated).
  std::string network_profile;
  std::string lan_config_file;
  std::string lan_interface;
  std::vector<std::string> lan_peers;
  std::string dds_profile_file;
  std::string scenario_file;
  /// A tandem keystore: run with DDS Security as the identity enclaves/<name> of it.
  std::string secure_dir;
  bool fast_statistics = false;         // Fast DDS statistics topics (docs/monitoring.md)
  /// Hot standby (ServiceMain::enable_standby): "primary" or "backup", and the ownership
  /// strength of the writers on the standby topics (default: 100 primary, 50 backup).
  std::string role = "primary";
  std::optional<int32_t> ownership_strength;
  /// Set by enable_standby(): this service writes standby topics, as a primary or a backup.
  bool standby_writer = false;
  /// Scheduling (config/scheduling.yaml, docs/realtime.md): an overlay file, and overrides of
  /// its policy, this service's priority and CPUs.
  std::string sched_config_file;
  std::optional<std::string> sched_policy;
  std::optional<int> sched_priority;
  std::optional<std::vector<int>> cpus;
  /// udp or shm (bus::ParticipantConfig::transport); empty: $TANDEM_TRANSPORT, else udp.
  std::string transport;
};

/// The network settings a participant gets from the options and the environment; throws
/// std::invalid_argument naming the option or variable when they contradict each other.
struct NetworkSettings {
  std::string profile;   // "localhost" or "lan"
  std::string lan_interface;
  std::vector<std::string> lan_peers;
  std::string describe() const;
};
NetworkSettings resolve_network(const ServiceOptions& options);

}  // namespace tandem::runtime
