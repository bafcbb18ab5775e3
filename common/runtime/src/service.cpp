#include "tandem/runtime/service.hpp"

#include <pthread.h>
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "tandem/config/config.hpp"

namespace tandem::runtime {

// ------------------------------------------------------------------ main

namespace {
std::atomic<ServiceContext*> g_context{nullptr};
std::atomic<bool> g_signalled{false};
std::atomic<int> g_stop_signal{0};

void block_stop_signals(sigset_t& set) {
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  // Blocked before any thread exists, so every DDS thread inherits the mask and only the
  // signal thread below ever sees these signals.
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}
}  // namespace

ServiceMain::ServiceMain(std::string kind, std::string description) : kind_(std::move(kind)), app_(std::move(description)) {
  app_.add_option("--dds", options_.dds, "DDS vendor: fastdds or cyclonedds (default: $TANDEM_DDS, else cyclonedds)");
  app_.add_option("--params", options_.params_file, "parameter YAML file (default: built-in = config/default.yaml)");
  app_.add_option("--set", options_.sets, "override a parameter: dotted.key=value (repeatable)")->take_all();
  app_.add_option("--mode", options_.mode, "timing mode: lockstep or realtime")->capture_default_str();
  app_.add_option("--log-level", options_.log_level, "trace, debug, info, warn, error")->capture_default_str();
  app_.add_option("--name", options_.name, "service instance name (heartbeat key)");
  app_.add_option("--peer-timeout-s", options_.peer_timeout_s,
                  "give up when peers are missing this long (default: $TANDEM_PEER_TIMEOUT_S, else 30)")
      ->capture_default_str();
  app_.add_option("--network-profile", options_.network_profile,
                  "localhost (default: $TANDEM_NETWORK_PROFILE, else localhost) or lan");
  app_.add_option("--lan-config", options_.lan_config_file,
                  "lan profile: YAML file with interface and optional peers (default: $TANDEM_LAN_CONFIG)");
  app_.add_option("--lan-interface", options_.lan_interface,
                  "lan profile: interface name or IPv4 address (default: the file's, else $TANDEM_LAN_INTERFACE)");
  app_.add_option("--lan-peers", options_.lan_peers,
                  "lan profile: unicast discovery peers, comma-separated IPv4 addresses (no multicast); "
                  "default: the file's, else $TANDEM_LAN_PEERS");
  app_.add_option("--dds-profile", options_.dds_profile_file, "vendor XML profile file (overrides the built-in one)");
  app_.add_option("--secure", options_.secure_dir,
                  "DDS Security: keystore directory (tandem keystore); the service runs as its identity "
                  "enclaves/<name> and refuses to start if security is not active");
  app_.add_option("--sched-config", options_.sched_config_file,
                  "scheduling overlay YAML (layout: config/scheduling.yaml; default: $TANDEM_SCHED_CONFIG, else the built-in)")
      ->envname("TANDEM_SCHED_CONFIG");
  app_.add_option("--sched-policy", options_.sched_policy,
                  "fifo (SCHED_FIFO where allowed) or other (default: $TANDEM_SCHED_POLICY, else the scheduling file's)")
      ->check(CLI::IsMember({"fifo", "other"}))
      ->envname("TANDEM_SCHED_POLICY");
  app_.add_option("--sched-priority", options_.sched_priority,
                  "SCHED_FIFO priority of this service, 1..98 (default: the scheduling file's for its kind)")
      ->check(CLI::Range(1, 98));
  app_.add_option("--cpus", options_.cpus, "CPUs this service may run on, comma-separated (default: the scheduling file's)")
      ->delimiter(',')
      ->check(CLI::Range(0, 1023));
  app_.add_option("--transport", options_.transport,
                  "udp, or shm: Fast DDS's same-host shared memory as well (default: $TANDEM_TRANSPORT, else udp)")
      ->check(CLI::IsMember({"udp", "shm"}));
  app_.add_flag("--fast-statistics", options_.fast_statistics,
                "Fast DDS: publish the _fastdds_statistics_* topics (also $TANDEM_FAST_STATISTICS=1)")
      ->envname("TANDEM_FAST_STATISTICS");
  app_.add_flag("--check", options_.check,
                "check the options, the parameters (and the scenario) as at start, then exit: 0 if the service would "
                "start with them, 2 with the first problem (nothing joins the bus)");
}

void ServiceMain::enable_standby() {
  options_.standby_writer = true;
  app_.add_option("--role", options_.role, "hot standby: primary, or backup (follows the primary, takes over when it dies)")
      ->check(CLI::IsMember({"primary", "backup"}))
      ->capture_default_str();
  app_.add_option("--ownership-strength", options_.ownership_strength,
                  "DDS ownership strength of the standby topics' writers (default: 100 primary, 50 backup)")
      ->check(CLI::Range(0, 1'000'000'000));
}

void ServiceMain::require_scenario() {
  app_.add_option("--scenario", options_.scenario_file, "scenario YAML file")->required();
}

int ServiceMain::run(int argc, char** argv, const std::function<void(ServiceContext&)>& body) {
  if (const auto code = tandem::cli::parse(app_, argc, argv)) return *code;
  if (options_.name.empty()) options_.name = default_name_;
  // Containers started one by one by a compose tool may take longer than the default to all be
  // up: their image sets the peer timeout in the environment (the option still wins).
  if (app_.count("--peer-timeout-s") == 0) {
    if (const char* env = std::getenv("TANDEM_PEER_TIMEOUT_S"); env && *env) {
      char* end = nullptr;
      const double v = std::strtod(env, &end);
      if (end == env || *end != '\0' || !(v > 0) || !std::isfinite(v)) {
        std::cerr << "tandem-" << kind_ << ": TANDEM_PEER_TIMEOUT_S '" << env
                  << "': expected a number of seconds > 0\n";
        return 2;
      }
      options_.peer_timeout_s = v;
    }
  }
  if (options_.name.empty() && options_.role == "backup") options_.name = kind_ + "-backup";
  const std::string who = "tandem-" + kind_ + (options_.name.empty() ? "" : " (" + options_.name + ")");
  sigset_t stop_signals;
  block_stop_signals(stop_signals);
  std::thread signal_thread([stop_signals] {
    int sig = 0;
    while (sigwait(&stop_signals, &sig) == 0) {
      if (sig == 0) continue;
      int none = 0;
      g_stop_signal.compare_exchange_strong(none, sig);   // the first one
      g_signalled.store(true);
      if (ServiceContext* ctx = g_context.load()) ctx->request_stop();
    }
  });
  signal_thread.detach();

  try {
    if (options_.check) {
      resolve_setup(kind_, options_.name.empty() ? kind_ : options_.name, options_);
      bus::FaultPlan::from_env();   // the runner's TANDEM_FAULTS
      return 0;
    }
    spdlog::level::from_str(options_.log_level);
    ServiceContext ctx(kind_, options_);
    g_context.store(&ctx);
    if (g_signalled.load()) ctx.request_stop();
    body(ctx);
    g_context.store(nullptr);
    return 0;
  } catch (const std::exception& e) {
    const int code = exit_code_of(e);
    std::cerr << who << ": " << (code == 1 ? "error: " : "") << e.what() << '\n';
    return code;
  }
}

int exit_code_of(const std::exception& e) {
  if (dynamic_cast<const config::ConfigError*>(&e) || dynamic_cast<const bus::BusError*>(&e) ||
      dynamic_cast<const std::invalid_argument*>(&e)) {
    return 2;
  }
  if (dynamic_cast<const PeerTimeout*>(&e)) return 3;
  return 1;
}

int stop_signal() { return g_stop_signal.load(); }

}  // namespace tandem::runtime
