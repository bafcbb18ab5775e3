// Loading, validating and recording Tandem's parameters and scenarios as YAML.
//
// Parameters: config/default.yaml documents every key. A parameter file is an overlay on the
// defaults of tandem::control::Params (keys it omits keep their defaults); every key it does
// give is validated (unknown key, wrong type, non-finite, out of range, bad enum, list size),
// then the `--set dotted.key=value` items are applied in order, then cross-field checks run.
//
// `controller_model: same_as_plant` (the default) makes the controllers' model a copy of the
// plant's vehicle keys as they stand after the file and before any --set, so that
// `--set plant.payload_mass_kg=0.9` creates a model mismatch. A controller_model mapping
// overlays that copy. Inside a --set, `controller_model=same_as_plant` copies the plant as it
// stands at that point.
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tandem/config/deployment.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/scenario.hpp"

namespace tandem::config {

/// Any invalid configuration. what() reads
/// "<source>: key '<dotted.key>': value <v> <problem>: expected <form>", where source is the
/// file path or "--set"; source() and key() give the parts separately.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string source, std::string key, const std::string& message)
      : std::runtime_error(message), source_(std::move(source)), key_(std::move(key)) {}
  const std::string& source() const { return source_; }
  /// Dotted key with list indices, e.g. "forces[1].start_s"; empty for the whole document.
  const std::string& key() const { return key_; }

 private:
  std::string source_;
  std::string key_;
};

/// What a parameter file holds: the control parameters, and the deployment's settings that sit
/// under the same keys (control.standby; config/deployment.hpp) but are not the control
/// library's business.
struct Settings {
  control::Params params{};
  Deployment deployment{};
};

/// The struct defaults, overlaid by `file` (if given), then by each `dotted.key=value` of
/// `sets` (the value is parsed as YAML, so lists and mappings work).
Settings load_settings(const std::optional<std::filesystem::path>& file,
                       const std::vector<std::string>& sets);
/// As load_settings, from YAML text; `source` names it in error messages.
Settings settings_from_yaml(std::string_view yaml_text, std::string_view source,
                            const std::vector<std::string>& sets = {});

/// load_settings(...).params: for the in-process tools, which have no deployment (the file's
/// deployment keys are validated all the same).
control::Params load_params(const std::optional<std::filesystem::path>& file,
                            const std::vector<std::string>& sets);

/// As load_params, from YAML text; `source` names it in error messages.
control::Params params_from_yaml(std::string_view yaml_text, std::string_view source,
                                 const std::vector<std::string>& sets = {});

/// A scenario file: name, duration_s and takeoff are required; initial_position_m, forces and
/// landing are optional.
control::Scenario load_scenario(const std::filesystem::path& file);

/// As load_scenario, from YAML text; `source` names it in error messages.
control::Scenario scenario_from_yaml(std::string_view yaml_text, std::string_view source);

/// The LAN network file of `--network-profile lan` (docs/deployment.md):
///   interface: eth0            # required: interface name or its IPv4 address
///   peers: [192.168.1.20, ...] # optional: unicast discovery peers (empty: multicast)
struct LanConfig {
  std::string interface;
  std::vector<std::string> peers;
};
LanConfig load_lan_config(const std::filesystem::path& file);
/// As load_lan_config, from YAML text; `source` names it in error messages.
LanConfig lan_config_from_yaml(std::string_view yaml_text, std::string_view source);

/// How a service process is scheduled (config/scheduling.yaml, docs/realtime.md).
struct ServiceScheduling {
  int priority = 0;          // SCHED_FIFO priority 1..98; 0: not real-time
  std::vector<int> cpus;     // CPUs it may run on; empty: any
};
struct SchedulingConfig {
  std::string policy = "fifo";   // "fifo" or "other"
  bool lock_memory = true;
  int prefault_heap_mib = 0;
  int thread_stack_kib = 0;
  /// Service kind (plant, agent, allocator, ...) -> its scheduling; every kind of
  /// config/scheduling.yaml is present.
  std::vector<std::pair<std::string, ServiceScheduling>> services;
  /// The entry of `kind`; throws ConfigError naming the kind if the file has none.
  const ServiceScheduling& service(const std::string& kind) const;
};
/// config/scheduling.yaml as built in, overlaid by `file` if given.
SchedulingConfig load_scheduling(const std::optional<std::filesystem::path>& file);
/// As load_scheduling, overlaying YAML text; `source` names it in error messages.
SchedulingConfig scheduling_from_yaml(std::string_view yaml_text, std::string_view source);

/// Every parameter, fully written out (controller_model as a mapping), such that
/// params_from_yaml(params_to_yaml(p)) reproduces p exactly for any p that passes validation
/// (angles in radians are written as the degree value that loads back to the same double).
std::string params_to_yaml(const control::Params& params);
/// The same with the deployment's settings: settings_from_yaml(settings_to_yaml(s)) reproduces s.
std::string settings_to_yaml(const Settings& settings);

/// The scenario, fully written out; scenario_from_yaml(scenario_to_yaml(s)) reproduces s.
std::string scenario_to_yaml(const control::Scenario& scenario);

}  // namespace tandem::config
