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

// ------------------------------------------------------------------ context

ServiceContext::ServiceContext(std::string service_kind, const ServiceOptions& o)
    : kind_(std::move(service_kind)),
      name_(o.name.empty() ? kind_ : o.name),
      mode_(parse_mode(o.mode)),
      backup_(o.role == "backup"),
      strength_(o.ownership_strength.value_or(backup_ ? 50 : 100)),
      peer_timeout_s_(o.peer_timeout_s) {
  logger_ = spdlog::stderr_color_mt(name_);
  logger_->set_pattern("[%H:%M:%S.%e] [%n] [%l] %v");
  logger_->set_level(spdlog::level::from_str(o.log_level));
  logger_->flush_on(spdlog::level::warn);

  params_ = config::load_params(o.params_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.params_file),
                                o.sets);
  if (!o.scenario_file.empty()) scenario_ = config::load_scenario(o.scenario_file);
  use_standby_ownership(params_.control.standby.enabled);
  if (backup_ && !params_.control.standby.enabled) {
    throw std::invalid_argument("--role backup needs control.standby.enabled=true in every process of the system "
                                "(deploy/compose.standby.yaml sets it)");
  }
  if (params_.control.standby.enabled && strength_ >= params_.control.standby.takeover_strength) {
    throw std::invalid_argument("--ownership-strength " + std::to_string(strength_) +
                                ": expected less than control.standby.takeover_strength (" +
                                std::to_string(params_.control.standby.takeover_strength) +
                                "), the strength a backup raises its writers to when it takes over");
  }

  // Before the participant: the middleware's threads inherit the policy, the priority, the
  // stack size and the CPUs (docs/realtime.md).
  const config::SchedulingConfig plan = config::load_scheduling(
      o.sched_config_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.sched_config_file));
  // A kind may have a lockstep entry of its own ("<kind>-lockstep"): the recorder, outside the
  // loop in realtime, keeps up with a lockstep chain only at the chain's priority.
  const std::string lockstep_kind = kind_ + "-lockstep";
  const bool own_lockstep_entry =
      mode_ == Mode::lockstep && std::any_of(plan.services.begin(), plan.services.end(),
                                             [&](const auto& entry) { return entry.first == lockstep_kind; });
  scheduling_ = apply_scheduling(
      scheduling_request(plan, own_lockstep_entry ? lockstep_kind : kind_, o.sched_policy, o.sched_priority, o.cpus));
  for (const std::string& warning : scheduling_.warnings) logger_->warn("{}", warning);
  logger_->info("scheduling: {}", scheduling_.describe());

  // The recorder (its name in $TANDEM_RECORDER) reads every topic: each writer waits for it too.
  if (const char* recorder = std::getenv("TANDEM_RECORDER"); recorder && *recorder && name_ != recorder) {
    extra_readers_ = 1;
  }

  // Before any reader exists: readers take the plan when they subscribe.
  const bus::FaultPlan faults = bus::FaultPlan::from_env();
  if (!faults.empty()) {
    bus::install_fault_plan(faults, params_.control.dt_s());
    faults_active_ = true;
    logger_->info("fault injection active: {}", faults.describe());
  }

  const bus::Vendor vendor = bus::resolve_vendor(o.dds);
  bus::ParticipantConfig pc;
  pc.domain_id = bus::resolve_domain_id(0);
  pc.name = name_;
  const NetworkSettings network = resolve_network(o);
  pc.network_profile = network.profile;
  pc.lan_interface = network.lan_interface;
  pc.lan_peers = network.lan_peers;
  pc.profile_file = o.dds_profile_file;
  pc.transport = o.transport;
  if (pc.transport.empty()) {
    const char* env = std::getenv("TANDEM_TRANSPORT");
    pc.transport = env && *env ? env : "udp";
  }
  if (pc.transport != "udp" && pc.transport != "shm") {
    throw std::invalid_argument("transport '" + pc.transport + "' (--transport or $TANDEM_TRANSPORT): expected udp or shm");
  }
  if (pc.transport == "shm" && vendor == bus::Vendor::cyclonedds) {
    // A mixed system asks every process for shm; Cyclone's (iceoryx) is not integrated yet.
    logger_->warn("transport shm: Cyclone DDS's shared memory (iceoryx) is not integrated yet: this process uses UDP "
                  "loopback; its Fast DDS peers reach it over UDP");
    pc.transport = "udp";
  }
  // Hot standby: a Fast DDS reader gives up a dead EXCLUSIVE owner only with its participant,
  // so a writer of the standby topics announces a short participant lease. Only those: the
  // announcements cost CPU in every participant, and the loss of any other participant is a
  // failsafe anyway.
  if (params_.control.standby.enabled && o.standby_writer) {
    pc.participant_lease_ms = static_cast<int>(std::lround(params_.control.standby.participant_lease_ms));
  }
  if (!o.secure_dir.empty()) {
    const std::filesystem::path enclave = std::filesystem::path(o.secure_dir) / "enclaves" / name_;
    if (!std::filesystem::is_directory(enclave)) {
      throw bus::BusError("--secure " + o.secure_dir + ": no identity for '" + name_ + "' (" + enclave.string() +
                          "): create it with 'tandem keystore add-service " + o.secure_dir + " " + name_ + "'");
    }
    pc.security_dir = enclave.string();
  }
  // With --secure, create() refuses unless security is active on the participant it made.
  pc.fast_statistics = o.fast_statistics;
  if (o.fast_statistics && vendor != bus::Vendor::fastdds) {
    logger_->warn("--fast-statistics has no effect on {}: only Fast DDS has statistics topics",
                  bus::to_string(vendor));
  }
  participant_.emplace(bus::Participant::create(vendor, pc));
  logger_->info("{} on {} (domain {}, {} mode, network {}, transport {}{}, {} with ownership strength {})", name_,
                participant_->library_version(), pc.domain_id, to_string(mode_), network.describe(), pc.transport,
                participant_->security_active() ? ", DDS Security active" : "", backup_ ? "backup" : "primary", strength_);

  heartbeat_writer_.emplace(participant_->writer<msg::Heartbeat>(topics::heartbeat, qos_for(topics::heartbeat, mode_, params_.control.rate_hz)));
  status_writer_.emplace(participant_->writer<msg::FailsafeStatus>(topics::status, qos_for(topics::status, mode_, params_.control.rate_hz)));
  heartbeat_thread_ = std::thread([this] { heartbeat_loop(); });
}

void ServiceContext::report_transition(long long step, const std::string& input, const std::string& from,
                                       const std::string& to, const std::string& reason) {
  msg::FailsafeStatus st;
  st.service = name_;
  st.header.step = step;
  st.header.stamp_ns = wall_clock_ns();
  st.t_s = static_cast<double>(step) * params_.control.dt_s();
  st.input = input;
  st.from_mode = from;
  st.to_mode = to;
  st.reason = reason;
  {
    std::lock_guard lock(status_mutex_);
    st.header.seq = ++status_seq_;
    status_writer_->write(st);
  }
  set_mode_text(to);
  logger_->warn("failsafe at t={:.3f} s: {} -> {} ({} {})", st.t_s, from, to, input, reason);
}

ServiceContext::~ServiceContext() {
  request_stop();
  if (heartbeat_thread_.joinable()) heartbeat_thread_.join();
  set_state(ServiceState::stopping);
  publish_heartbeat();
  logger_->info("stopped: {} samples in, {} out, {} rejected", samples_in_.load(), samples_out_.load(),
                samples_rejected_.load());
  // Readers first (no more callbacks that could publish), then writers, then the participant.
  for (auto& e : endpoints_) {
    if (e.reader) e.owner.reset();
  }
  endpoints_.clear();
  status_writer_.reset();
  heartbeat_writer_.reset();
  participant_.reset();
  spdlog::drop(name_);
}

const control::Scenario& ServiceContext::scenario() const {
  if (!scenario_) throw std::logic_error(name_ + " takes no scenario");
  return *scenario_;
}

void ServiceContext::reject(const std::string& topic, const std::string& reason) {
  const uint64_t n = samples_rejected_.fetch_add(1) + 1;
  const auto now = std::chrono::steady_clock::now();
  // Rate-limited per topic: a flood of bad samples must not flood the log (the count is in the
  // heartbeat), but every topic that had a bad sample shows up.
  std::lock_guard lock(reject_log_mutex_);
  auto [it, first] = last_reject_log_.try_emplace(topic, now);
  if (first || now - it->second > std::chrono::seconds(1)) {
    it->second = now;
    logger_->warn("rejected a sample on {}: {} ({} rejected so far)", topic, reason, n);
  }
}

bool ServiceContext::wait_ready() {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(peer_timeout_s_);
  for (;;) {
    const Endpoint* missing = nullptr;
    int matched = 0;
    for (const auto& e : endpoints_) {
      matched = e.writer ? e.writer->status().matched_readers : e.reader->status().matched_writers;
      if (matched < e.expected_peers) {
        missing = &e;
        break;
      }
    }
    if (!missing) break;
    if (std::chrono::steady_clock::now() > deadline) {
      throw PeerTimeout("no peers for too long: " + missing->topic + " has " + std::to_string(matched) + " matched " +
                        (missing->writer ? "reader(s)" : "writer(s)") + " after " + std::to_string(peer_timeout_s_) +
                        " s, expected " + std::to_string(missing->expected_peers));
    }
    if (wait_for_stop(std::chrono::milliseconds(5))) return false;
  }
  set_state(ServiceState::ready);
  publish_heartbeat();
  logger_->info("ready: all {} endpoints matched", endpoints_.size());
  return true;
}

bool ServiceContext::wait_for_stop(std::chrono::nanoseconds timeout) {
  std::unique_lock lock(stop_mutex_);
  return stop_cv_.wait_for(lock, timeout, [this] { return stop_.load(); });
}

void ServiceContext::request_stop() {
  {
    std::lock_guard lock(stop_mutex_);
    stop_.store(true);
  }
  stop_cv_.notify_all();
}

void ServiceContext::set_mode_text(const std::string& text) {
  std::lock_guard lock(text_mutex_);
  mode_text_ = text;
}

void ServiceContext::set_detail(const std::string& text) {
  std::lock_guard lock(text_mutex_);
  detail_ = text;
}

void ServiceContext::publish_heartbeat() {
  msg::Heartbeat hb;
  hb.service = name_;
  hb.header.seq = ++heartbeat_seq_;
  hb.header.stamp_ns = wall_clock_ns();
  hb.vendor = std::string(bus::to_string(participant_->vendor()));
  hb.pid = static_cast<uint32_t>(getpid());
  hb.state = state_.load();
  hb.samples_in = samples_in_.load();
  hb.samples_out = samples_out_.load();
  hb.samples_rejected = samples_rejected_.load();
  {
    std::lock_guard lock(text_mutex_);
    hb.mode = mode_text_;
    hb.detail = detail_;
  }
  if (took_over_.load()) hb.detail += (hb.detail.empty() ? "" : "; ") + std::string("standby: took over");
  if (const uint64_t repeats = standby_repeats_.load()) {
    hb.detail += (hb.detail.empty() ? "" : "; ") + std::string("standby repeats dropped ") + std::to_string(repeats);
  }
  if (faults_active_) {
    const bus::FaultCounters c = bus::fault_counters();
    hb.detail += (hb.detail.empty() ? "" : "; ") + std::string("faults: dropped ") + std::to_string(c.dropped) +
                 " corrupted " + std::to_string(c.corrupted) + " delayed " + std::to_string(c.delayed);
  }
  heartbeat_writer_->write(hb);
}

void ServiceContext::heartbeat_loop() {
  while (!wait_for_stop(std::chrono::milliseconds(100))) publish_heartbeat();
}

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
}

bool ServiceContext::take_over_standby() {
  const int32_t strength = params_.control.standby.takeover_strength;
  if (strength_ >= strength) return false;
  for (const auto& endpoint : endpoints_) {
    if (endpoint.writer && is_standby_topic(endpoint.topic)) endpoint.writer->set_ownership_strength(strength);
  }
  strength_ = strength;
  took_over_.store(true);
  return true;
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
  try {
    app_.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app_.exit(e) == 0 ? 0 : 2;
  }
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
