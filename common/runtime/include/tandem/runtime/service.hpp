// The service main loop every Tandem service shares: command line, parameters, logging, the
// bus participant, publishers that stamp headers, validated subscriptions, readiness, the
// heartbeat, and clean shutdown on SIGINT/SIGTERM. A service's main() is wiring only.
// By concern: options.hpp (the options, the network they resolve to), context.hpp (what the
// body works with); this header, the entry point (ServiceMain).
#pragma once

#include "tandem/cli/parse.hpp"

#include <exception>
#include <functional>
#include <string>

#include "tandem/runtime/context.hpp"
#include "tandem/runtime/options.hpp"

namespace tandem::runtime {

/// The entry point of a service: parses the command line (with the options every service
/// shares), builds the context and runs `body`. Exit codes: 0 clean stop, 1 runtime error,
/// 2 bad command line, parameters, scenario or vendor, 3 peers missing for too long.
/// The exit code ServiceMain::run returns when `body` throws `e`: 2 for a bad configuration,
/// vendor or argument, 3 for a PeerTimeout, 1 otherwise.
int exit_code_of(const std::exception& e);
/// The first stop signal (SIGINT, SIGTERM, SIGHUP) the process received, 0 if none.
int stop_signal();

class ServiceMain {
 public:
  ServiceMain(std::string kind, std::string description);
  CLI::App& cli() { return app_; }
  /// Adds --scenario FILE (required) for services that need the scenario.
  void require_scenario();
  /// Adds --role primary|backup and --ownership-strength N for services that can run as a hot
  /// standby pair (docs/failsafe.md); a backup's default name is "<kind>-backup".
  void enable_standby();
  /// The instance name used when --name is not given (e.g. "agent-2"); call from a CLI callback.
  void default_name(std::string name) { default_name_ = std::move(name); }
  int run(int argc, char** argv, const std::function<void(ServiceContext&)>& body);

 private:
  std::string kind_;
  CLI::App app_;
  ServiceOptions options_;
  std::string default_name_;
};

}  // namespace tandem::runtime
