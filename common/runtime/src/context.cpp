#include "tandem/runtime/context.hpp"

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

// ------------------------------------------------------------------ context

ServiceSetup resolve_setup(const std::string& kind, const std::string& name, const ServiceOptions& o) {
  ServiceSetup setup;
  setup.mode = parse_mode(o.mode);
  setup.backup = o.role == "backup";
  const bool backup = setup.backup;
  const int strength = setup.ownership_strength = o.ownership_strength.value_or(backup ? 50 : 100);
  config::Settings settings = config::load_settings(
      o.params_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.params_file), o.sets);
  setup.params = std::move(settings.params);
  setup.deployment = settings.deployment;
  if (!o.scenario_file.empty()) setup.scenario = config::load_scenario(o.scenario_file);
  const config::StandbyParams& standby = setup.deployment.standby;
  if (backup && !standby.enabled) {
    throw std::invalid_argument("--role backup needs control.standby.enabled=true in every process of the system "
                                "(deploy/compose.standby.yaml sets it)");
  }
  if (standby.enabled && strength >= standby.takeover_strength) {
    throw std::invalid_argument("--ownership-strength " + std::to_string(strength) +
                                ": expected less than control.standby.takeover_strength (" +
                                std::to_string(standby.takeover_strength) +
                                "), the strength a backup raises its writers to when it takes over");
  }
  const config::SchedulingConfig plan = config::load_scheduling(
      o.sched_config_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(o.sched_config_file));
  // A kind may have a lockstep entry of its own ("<kind>-lockstep"): the recorder, outside the
  // loop in realtime, keeps up with a lockstep chain only at the chain's priority.
  const std::string lockstep_kind = kind + "-lockstep";
  const bool own_lockstep_entry =
      setup.mode == Mode::lockstep && std::any_of(plan.services.begin(), plan.services.end(),
                                                  [&](const auto& entry) { return entry.first == lockstep_kind; });
  setup.scheduling = scheduling_request(plan, own_lockstep_entry ? lockstep_kind : kind, o.sched_policy,
                                        o.sched_priority, o.cpus);

  setup.vendor = bus::resolve_vendor(o.dds);
  bus::ParticipantConfig& pc = setup.participant;
  pc.domain_id = bus::resolve_domain_id(0);
  pc.name = name;
  setup.network = resolve_network(o);
  pc.network_profile = setup.network.profile;
  pc.lan_interface = setup.network.lan_interface;
  pc.lan_peers = setup.network.lan_peers;
  pc.profile_file = o.dds_profile_file;
  pc.transport = o.transport;
  if (pc.transport.empty()) {
    const char* env = std::getenv("TANDEM_TRANSPORT");
    pc.transport = env && *env ? env : "udp";
  }
  if (pc.transport != "udp" && pc.transport != "shm") {
    throw std::invalid_argument("transport '" + pc.transport + "' (--transport or $TANDEM_TRANSPORT): expected udp or shm");
  }
  if (pc.transport == "shm" && setup.vendor == bus::Vendor::cyclonedds) {
    // A mixed system asks every process for shm; Cyclone's (iceoryx) is not integrated yet.
    setup.warnings.push_back("transport shm: Cyclone DDS's shared memory (iceoryx) is not integrated yet: this process "
                             "uses UDP loopback; its Fast DDS peers reach it over UDP");
    pc.transport = "udp";
  }
  // Hot standby: a Fast DDS reader gives up a dead EXCLUSIVE owner only with its participant,
  // so a writer of the standby topics announces a short participant lease. Only those: the
  // announcements cost CPU in every participant, and the loss of any other participant is a
  // failsafe anyway.
  if (standby.enabled && o.standby_writer) {
    pc.participant_lease_ms = static_cast<int>(std::lround(standby.participant_lease_ms));
  }
  if (!o.secure_dir.empty()) {
    const std::filesystem::path enclave = std::filesystem::path(o.secure_dir) / "enclaves" / name;
    if (!std::filesystem::is_directory(enclave)) {
      throw bus::BusError("--secure " + o.secure_dir + ": no identity for '" + name + "' (" + enclave.string() +
                          "): create it with 'tandem keystore add-service " + o.secure_dir + " " + name + "'");
    }
    pc.security_dir = enclave.string();
  }
  // With --secure, create() refuses unless security is active on the participant it made.
  pc.fast_statistics = o.fast_statistics;
  if (o.fast_statistics && setup.vendor != bus::Vendor::fastdds) {
    setup.warnings.push_back("--fast-statistics has no effect on " + std::string(bus::to_string(setup.vendor)) +
                             ": only Fast DDS has statistics topics");
  }
  return setup;
}

ServiceContext::ServiceContext(std::string service_kind, const ServiceOptions& o)
    : ServiceContext(service_kind, o, resolve_setup(service_kind, o.name.empty() ? service_kind : o.name, o)) {}

// Every option is resolved once, by resolve_setup (the same code as --check).
ServiceContext::ServiceContext(std::string service_kind, const ServiceOptions& o, ServiceSetup setup)
    : kind_(std::move(service_kind)),
      name_(o.name.empty() ? kind_ : o.name),
      mode_(setup.mode),
      backup_(setup.backup),
      strength_(setup.ownership_strength),
      peer_timeout_s_(o.peer_timeout_s) {
  logger_ = spdlog::stderr_color_mt(name_);
  logger_->set_pattern("[%H:%M:%S.%e] [%n] [%l] %v");
  logger_->set_level(spdlog::level::from_str(o.log_level));
  logger_->flush_on(spdlog::level::warn);

  params_ = std::move(setup.params);
  deployment_ = setup.deployment;
  scenario_ = std::move(setup.scenario);
  use_standby_ownership(deployment_.standby.enabled);

  // Before the participant: the middleware's threads inherit the policy, the priority, the
  // stack size and the CPUs (docs/realtime.md).
  scheduling_ = apply_scheduling(setup.scheduling);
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

  for (const std::string& warning : setup.warnings) logger_->warn("{}", warning);
  const bus::Vendor vendor = setup.vendor;
  const bus::ParticipantConfig& pc = setup.participant;
  const NetworkSettings& network = setup.network;
  participant_.emplace(bus::Participant::create(vendor, pc));
  logger_->info("{} on {} (domain {}, {} mode, network {}, transport {}{}, {} with ownership strength {})", name_,
                participant_->library_version(), pc.domain_id, to_string(mode_), network.describe(), pc.transport,
                participant_->security_active() ? ", DDS Security active" : "", backup_ ? "backup" : "primary", strength_);

  heartbeat_writer_.emplace(participant_->writer<msg::Heartbeat>(topics::heartbeat, qos_for(topics::heartbeat, mode_, params_.control.rate_hz)));
  status_writer_.emplace(participant_->writer<msg::FailsafeStatus>(topics::status, qos_for(topics::status, mode_, params_.control.rate_hz)));
  heartbeat_thread_ = std::thread([this] { heartbeat_loop(); });
}

void ServiceContext::report_transition(const chain::Transition& t) {
  msg::FailsafeStatus st;
  st.service = name_;
  st.header.step = t.step;
  st.header.stamp_ns = wall_clock_ns();
  st.t_s = static_cast<double>(t.step) * params_.control.dt_s();
  st.input = t.input;
  st.from_mode = msg::to_string(t.from);
  st.to_mode = msg::to_string(t.to);
  st.reason = t.reason;
  {
    std::lock_guard lock(status_mutex_);
    st.header.seq = ++status_seq_;
    status_writer_->write(st);
  }
  set_mode_text(st.to_mode);
  logger_->warn("failsafe at t={:.3f} s: {} -> {} ({} {})", st.t_s, st.from_mode, st.to_mode, st.input, st.reason);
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

bool ServiceContext::take_over_standby() {
  const int32_t strength = deployment_.standby.takeover_strength;
  if (strength_ >= strength) return false;
  for (const auto& endpoint : endpoints_) {
    if (endpoint.writer && is_standby_topic(endpoint.topic)) endpoint.writer->set_ownership_strength(strength);
  }
  strength_ = strength;
  took_over_.store(true);
  return true;
}

}  // namespace tandem::runtime
