// tandem-plant: integrates the dynamics from every agent's rotor commands, applies the
// scenario's human force, publishes the state and each force-torque sensor's raw reading, and
// writes the flight's trajectory.csv and summary.json. Lockstep: step k -> k+1 once every
// input of step k is in. Realtime: steps on the wall clock and measures the chain's latency.
#include <algorithm>
#include <array>
#include <iterator>
#include <filesystem>
#include <map>
#include <set>
#include <memory>
#include <sstream>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/flight_log.hpp"
#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/chain/simulate.hpp"
#include "tandem/chain/stages.hpp"
#include "tandem/control/live_push.hpp"
#include "tandem/runtime/liveness.hpp"
#include "tandem/runtime/outputs.hpp"
#include "tandem/runtime/periodic_clock.hpp"
#include "tandem/runtime/flight_record.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/state_store.hpp"
#include "tandem/runtime/step_inbox.hpp"
#include "tandem/runtime/timing.hpp"

using namespace tandem;
namespace topics = runtime::topics;

namespace {
constexpr std::size_t kRing = 4096;
struct Plant {
  Plant(runtime::ServiceContext& ctx, int n)
      : ctx(ctx), n(n), stage(ctx.params(), ctx.scenario()), record(ctx.params(), ctx.scenario(), ctx.mode()), rotors(n),
        // The state's readers: force bridge, admittance, position and attitude controllers, n agents.
        latest_cmd(n), state_out(ctx.publisher<msg::PlantState>(topics::state, 4 + n)),
        // The readings' readers: the bridge and the admittance (its own estimate).
        ft_out(ctx.publisher<msg::FtRaw>(topics::ft_raw, 2)), publish_ns(kRing, 0), arrivals(kRing, 0),
        hold(ctx.params(), n, ctx.mode() == runtime::Mode::realtime), states(ctx),
        live_push(ctx.params().plant.live_push, ctx.params().control.dt_s()) {}

  template <class T>
  void keep(runtime::StepInbox<T>& inbox, std::optional<T>& latest, const T& sample, const std::string& topic) {
    std::lock_guard lock(mutex);
    if (ctx.mode() == runtime::Mode::lockstep && !inbox.put(sample) && !failsafe_seen) {
      ctx.reject(topic, "stale or repeated step " + std::to_string(sample.header.step));
    }
    if (!latest || sample.header.step > latest->header.step) latest = sample;
    cv.notify_all();
  }

  void on_rotor(const msg::RotorCmd& c) {
    std::lock_guard lock(mutex);
    if (ctx.mode() == runtime::Mode::lockstep) {
      // Late commands (after a failsafe) are not errors: the newest is kept for the hand-back.
      if (!rotors.put(c, c.uav_id) && !failsafe_seen) {
        ctx.reject(topics::rotor_cmd, "stale, repeated or unknown uav " + std::to_string(c.uav_id));
      }
      if (c.uav_id >= 1 && c.uav_id <= n && (!latest_cmd[c.uav_id - 1] || c.header.step > latest_cmd[c.uav_id - 1]->header.step)) {
        latest_cmd[c.uav_id - 1] = c;
      }
    } else if (c.uav_id >= 1 && c.uav_id <= n) {
      latest_cmd[c.uav_id - 1] = c;
      const std::size_t slot = static_cast<std::size_t>(c.header.step) % kRing;
      if (++arrivals[slot] == n) latencies_ns.push_back(runtime::wall_clock_ns() - publish_ns[slot]);
    } else {
      ctx.reject(topics::rotor_cmd, "unknown uav " + std::to_string(c.uav_id));
    }
    cv.notify_all();
  }

  /// A person's live push (realtime): validated and bounded by control::LivePush; a rejected
  /// command is counted and reported, a limited one counted and logged once.
  void on_live_push(const msg::HumanForceCmd& c) {
    std::lock_guard lock(mutex);
    live_sources.insert(c.source);
    const auto outcome = live_push.command(chain::to_vec3(c.force_n), c.hold_s);
    if (outcome.verdict == control::LivePush::Verdict::rejected) {
      live_last_rejection = outcome.reason + " (from '" + c.source + "')";
      ctx.reject(topics::human_force_cmd, live_last_rejection);
    } else if (outcome.verdict == control::LivePush::Verdict::limited && live_push.counts().limited == 1) {
      ctx.log().warn("{}: {} (from '{}'; further ones counted in summary.json live_push.limited)",
                     topics::human_force_cmd, outcome.reason, c.source);
    }
  }

  /// The live push of the current step, on top of the scenario's pulses (before its state).
  void apply_live_push() {
    control::Vec3 f;
    {
      std::lock_guard lock(mutex);
      f = live_push.force_at(stage.step());
    }
    stage.set_live_force(f);
  }


  void on_heartbeat(const msg::Heartbeat& hb) {
    std::lock_guard lock(mutex);
    service_state[hb.service] = hb.state;
    last_heartbeat[hb.service] = std::chrono::steady_clock::now();
    rejected_by_service[hb.service] = hb.samples_rejected;
    cv.notify_all();
  }

  msg::PlantState publish_step() {
    msg::PlantState s = stage.state_message();
    chain::stamp_applied_modes(s, applied);
    // A UAV whose agent is lost flies its held command: the state says so, with its wrench
    // (the same chain::PlantStage::mark_held as tandem-sim).
    for (int i = 0; i < n; ++i) {
      if (hold.established(i) && !hold.live(i)) stage.mark_held(s, i);
    }
    for (msg::FtRaw f : stage.sensor_messages(s)) ft_out.publish(f);   // a copy: publish stamps it
    const std::size_t slot = static_cast<std::size_t>(s.header.step) % kRing;
    {
      std::lock_guard lock(mutex);
      arrivals[slot] = 0;
      publish_ns[slot] = runtime::wall_clock_ns();
    }
    state_out.publish(s);
    return s;
  }

  /// Blocks until `pred` holds (under the mutex) or a stop; throws after the peer timeout.
  template <class Pred>
  bool wait_for(Pred pred, double timeout_s, const std::function<std::string()>& what) {
    std::unique_lock lock(mutex);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!pred()) {
      if (ctx.stop_requested()) return false;
      if (cv.wait_until(lock, deadline) == std::cv_status::timeout && !pred()) {
        throw runtime::PeerTimeout(what());
      }
    }
    return true;
  }

  // Lockstep: step k -> k+1 once every input of step k is in. A lost service costs at most the
  // input timeout per step: a missing rotor command holds that UAV's last command, missing
  // telemetry repeats the last known (docs/failsafe.md).
  /// True if every step was flown (false: stopped).
  bool run_lockstep(long long steps, double timeout_s) {
    // The last of the chain's waits (chain::LockstepWaiter): an agent that lost its allocation
    // answers (with its held or local command) after its own wait, and that answer must make it in.
    const auto input_timeout =
        std::chrono::duration<double, std::milli>(chain::lockstep_wait_ms(ctx.deployment().lockstep_input_timeout_ms, chain::LockstepWaiter::plant));
    auto last_command_seen = std::chrono::steady_clock::now();
    // The telemetry the flight record repeats when it is missing: the failsafes' freshness rule.
    const runtime::InputLiveness fresh_input = chain::failsafe_liveness(ctx.params(), false, chain::Flapping::hand_back);
    runtime::InputLiveness ref_live = fresh_input, sp_live = fresh_input, w_live = fresh_input;
    std::vector<const msg::RotorCmd*> this_step(n), newest(n);
    msg::Reference r;
    msg::AttitudeSetpoint sp;
    msg::WrenchCmd w;
    const auto started = std::chrono::steady_clock::now();
    long long k = 0;
    for (; k < steps && !ctx.stop_requested(); ++k) {
      // Paced (e.g. 1x for restart tests): a restart then costs sim time as it would in flight.
      if (pace > 0.0) std::this_thread::sleep_until(started + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                                  std::chrono::duration<double>(k * ctx.params().control.dt_s() / pace)));
      const msg::PlantState s = publish_step();
      std::unique_lock lock(mutex);
      // Wait for every input that is live; a lost one is not waited for, except the command of
      // an agent that is still running (its heartbeat says so): the plant is the clock, and
      // without waiting for it the agent could never answer a step in time again to be handed
      // back (after a few bad state samples, say). A dead agent costs nothing per step.
      const auto in_or_lost = [&] {
        for (int i = 0; i < n; ++i) {
          if ((hold.live(i) || !hold.established(i) || agent_alive(i)) && !rotors.has(k, i + 1)) return false;
        }
        return (refs.complete(k) || !ref_live.live()) && (setpoints.complete(k) || !sp_live.live()) &&
               (wrenches.complete(k) || !w_live.live());
      };
      // Until every input was fresh once, wait as long as for peers (start-up may be slow).
      bool established = true;
      for (int i = 0; i < n; ++i) established = established && hold.established(i);
      established = established && ref_live.established() && sp_live.established() && w_live.established();
      const auto deadline = std::chrono::steady_clock::now() +
                            (established ? std::chrono::duration_cast<std::chrono::steady_clock::duration>(input_timeout)
                                         : std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s)));
      while (!in_or_lost() && !ctx.stop_requested() && cv.wait_until(lock, deadline) != std::cv_status::timeout) {}
      if (ctx.stop_requested()) return false;
      const auto got = rotors.take_available(k);
      const auto telemetry = [&](auto& inbox, const auto& latest, auto& value, runtime::InputLiveness& live) {
        if (inbox.complete(k)) {
          value = inbox.take(k).front();
        } else {
          inbox.drop_before(k + 1);
          if (latest) value = *latest;   // the newest known, possibly late
        }
        if (latest) live.saw(std::min<long long>(k, latest->header.step));
        live.evaluate(k);
      };
      telemetry(refs, latest_ref, r, ref_live);
      telemetry(setpoints, latest_setpoint, sp, sp_live);
      telemetry(wrenches, latest_wrench, w, w_live);
      if (!ref_live.live() || !sp_live.live() || !w_live.live()) failsafe_seen = true;
      lock.unlock();
      // A missing rotor command holds that UAV's last command (chain::CommandHold, as tandem-sim).
      bool any = false;
      for (int i = 0; i < n; ++i) {
        this_step[i] = got[i] ? &*got[i] : nullptr;
        newest[i] = latest_cmd[i] ? &*latest_cmd[i] : nullptr;
        any = any || got[i];
      }
      if (!all_in_once(got)) failsafe_seen = true;
      const std::vector<msg::RotorCmd> cmds = hold.apply(k, this_step, newest);
      missing_commands = static_cast<uint64_t>(hold.missing_commands());
      report_hold_transitions();
      if (any) {
        last_command_seen = std::chrono::steady_clock::now();
      } else if (std::chrono::steady_clock::now() - last_command_seen > std::chrono::duration<double>(timeout_s)) {
        throw runtime::PeerTimeout("step " + std::to_string(k) + ": no rotor command from any agent for " +
                                   std::to_string(timeout_s) + " s");
      }
      if (all_in_once(got)) record.record_hops(s, r, sp, w, cmds);
      record.record({s, r, sp, w, cmds, stage.human_force()});
      apply(cmds);
      publish_sim_clock(k + 1);
      states.keep(k);
    }
    return k == steps;
  }

  /// Applies the step's commands; the next state says who flew it (the chain or the agents'
  /// failsafes), which the admittance needs for a bumpless hand-back.
  void apply(const std::vector<msg::RotorCmd>& cmds) {
    stage.apply(cmds);
    applied = cmds;
  }

  static bool all_in_once(const std::vector<std::optional<msg::RotorCmd>>& got) {
    return std::all_of(got.begin(), got.end(), [](const auto& c) { return c.has_value(); });
  }

  /// The runner fires process faults at sim times it reads from this file (docs/runner.md).
  void publish_sim_clock(long long next_step) {
    if (clock_file.empty() || next_step % 20 != 0) return;
    const std::string tmp = clock_file + ".tmp";
    if (std::FILE* f = std::fopen(tmp.c_str(), "w")) {
      std::fprintf(f, "%.6f\n", static_cast<double>(next_step) * ctx.params().control.dt_s());
      std::fclose(f);
      std::rename(tmp.c_str(), clock_file.c_str());
    }
  }

  void report_hold_transitions() {
    for (const chain::Transition& t : hold.transitions().take()) ctx.report_transition(t);
  }

  /// True if every step was flown (false: stopped).
  bool run_realtime(long long steps) {
    const int64_t period_ns = static_cast<int64_t>(1e9 / ctx.params().control.rate_hz);
    // An agent that stops answering (killed, or its host cut off) is lost after the realtime
    // stale periods and handed back once its commands return (docs/failsafe.md).
    std::vector<const msg::RotorCmd*> this_step(n), newest(n);
    clock.emplace(period_ns);
    apply_live_push();
    msg::PlantState s = publish_step();
    long long k = 1;
    for (; k < steps && !ctx.stop_requested(); ++k) {
      clock->wait_for_step(k);
      std::vector<msg::RotorCmd> cmds;
      msg::Reference r; msg::AttitudeSetpoint sp; msg::WrenchCmd w;
      {
        std::lock_guard lock(mutex);
        // This step's commands answer the state of step k - 1; a late one is applied as it is
        // (the newest), a missing one holds the UAV's last command (idle before the first).
        bool all_on_time = true;
        for (int i = 0; i < n; ++i) {
          const bool on_time = latest_cmd[i] && latest_cmd[i]->header.step == k - 1;
          this_step[i] = on_time ? &*latest_cmd[i] : nullptr;
          newest[i] = latest_cmd[i] ? &*latest_cmd[i] : nullptr;
          if (!on_time) {
            all_on_time = false;
            if (latest_cmd[i]) ++late_commands; else ++missing_commands;
          }
        }
        if (!all_on_time) ++deadline_misses;
        cmds = hold.apply(k, this_step, newest);
        if (latest_ref) r = *latest_ref;
        if (latest_setpoint) sp = *latest_setpoint;
        if (latest_wrench) w = *latest_wrench;
      }
      report_hold_transitions();
      record.record({s, r, sp, w, cmds, stage.human_force()});
      apply(cmds);
      publish_sim_clock(k);
      states.keep(k);
      apply_live_push();
      s = publish_step();
    }
    return k >= steps;
  }

  runtime::ServiceContext& ctx;
  int n;
  chain::PlantStage stage;              // the world (plant.engine)
  runtime::FlightRecord record;         // trajectory.csv and summary.json
  std::mutex mutex;
  std::condition_variable cv;
  runtime::StepInbox<msg::RotorCmd> rotors;
  runtime::StepInbox<msg::Reference> refs;
  runtime::StepInbox<msg::AttitudeSetpoint> setpoints;
  runtime::StepInbox<msg::WrenchCmd> wrenches;
  std::vector<std::optional<msg::RotorCmd>> latest_cmd;
  std::optional<msg::Reference> latest_ref;
  std::optional<msg::AttitudeSetpoint> latest_setpoint;
  std::optional<msg::WrenchCmd> latest_wrench;
  std::map<std::string, uint8_t> service_state;
  std::map<std::string, std::chrono::steady_clock::time_point> last_heartbeat;

  /// The agent of UAV i (0-based) is running: its heartbeat (every 100 ms) is recent (mutex held).
  bool agent_alive(int i) const {
    const auto it = last_heartbeat.find("agent-" + std::to_string(i + 1));
    return it != last_heartbeat.end() && std::chrono::steady_clock::now() - it->second < std::chrono::milliseconds(300);
  }
  bool failsafe_seen = false;   // from then on late samples are expected, not rejected
  std::string clock_file = [] { const char* f = std::getenv("TANDEM_SIM_CLOCK_FILE"); return f ? std::string(f) : std::string(); }();
  runtime::Publisher<msg::PlantState> state_out;
  runtime::Publisher<msg::FtRaw> ft_out;
  std::vector<int64_t> publish_ns;
  std::vector<int> arrivals;
  std::vector<int64_t> latencies_ns;
  uint64_t deadline_misses = 0, late_commands = 0, missing_commands = 0;
  std::optional<runtime::PeriodicClock> clock;   // realtime
  std::vector<msg::RotorCmd> applied;   // the commands of the step before
  chain::CommandHold hold;   // a lost agent's UAV keeps its last command (hold-command)
  double pace = 0.0;   // lockstep: at most this many times real time; 0 unpaced
  std::map<std::string, uint64_t> rejected_by_service;   // from the heartbeats
  runtime::RestartStateStore states;    // what a restarted service resumes from
  control::LivePush live_push;   // under the mutex, like the two below
  std::string live_last_rejection;
  std::set<std::string> live_sources;
};

std::vector<std::string> expected_services(const std::string& spec, int n) {
  std::vector<std::string> names;
  if (spec == "none") return names;
  if (spec != "default") {
    std::stringstream ss(spec);
    for (std::string item; std::getline(ss, item, ',');) if (!item.empty()) names.push_back(item);
  } else {
    names = {"force-bridge", "admittance", "position-ctrl", "attitude-ctrl", "allocator"};
    for (int i = 1; i <= n; ++i) names.push_back("agent-" + std::to_string(i));
  }
  // A recorder must be matched before step 0, or the recording would miss the first samples.
  const char* recorder = std::getenv("TANDEM_RECORDER");
  if (recorder && *recorder && std::find(names.begin(), names.end(), recorder) == names.end()) names.push_back(recorder);
  return names;
}
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("plant", "tandem-plant: the simulated aerial system, its force sensors and the flight record");
  svc.require_scenario();
  std::string out_dir = ".";
  std::string expect = "default";
  svc.cli().add_option("--out", out_dir, "directory for trajectory.csv and summary.json")->capture_default_str();
  double pace = 0.0;
  svc.cli()
      .add_option("--pace", pace, "lockstep: run at most this many times faster than real time (0: as fast as it goes)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  svc.cli().add_option("--expect", expect, "services to wait for before starting: default, none, or a comma list")
      ->capture_default_str();
  return svc.run(argc, argv, [&](runtime::ServiceContext& ctx) {
    const int n = ctx.params().plant.vehicle.uav_count();
    auto p = std::make_shared<Plant>(ctx, n);
    p->pace = pace;
    ctx.subscribe<msg::RotorCmd>(topics::rotor_cmd, n, [p](const msg::RotorCmd& c, const bus::SampleInfo&) { p->on_rotor(c); });
    ctx.subscribe<msg::Reference>(topics::reference, 1, [p](const msg::Reference& r, const bus::SampleInfo&) {
      p->states.saw_reference(r);
      p->keep(p->refs, p->latest_ref, r, topics::reference);
    });
    ctx.subscribe<msg::AttitudeSetpoint>(topics::setpoint, 1, [p](const msg::AttitudeSetpoint& s, const bus::SampleInfo&) { p->keep(p->setpoints, p->latest_setpoint, s, topics::setpoint); });
    ctx.subscribe<msg::WrenchCmd>(topics::wrench_cmd, 1, [p](const msg::WrenchCmd& w, const bus::SampleInfo&) { p->keep(p->wrenches, p->latest_wrench, w, topics::wrench_cmd); });
    ctx.subscribe<msg::FailsafeStatus>(topics::status, 0, [p](const msg::FailsafeStatus& st, const bus::SampleInfo&) { p->record.add_event(st); });
    ctx.subscribe<msg::Heartbeat>(topics::heartbeat, 0, [p](const msg::Heartbeat& hb, const bus::SampleInfo&) { p->on_heartbeat(hb); });
    // A person's live push: realtime only (a lockstep flight is reproducible, a hand is not).
    const bool live_push = ctx.mode() == runtime::Mode::realtime && ctx.params().plant.live_push.enabled;
    if (live_push) {
      ctx.subscribe<msg::HumanForceCmd>(topics::human_force_cmd, 0, [p](const msg::HumanForceCmd& c, const bus::SampleInfo&) { p->on_live_push(c); });
    }
    // The flight record is written however the flight ends (docs/runner.md, "How a run ends"):
    // with every step flown and why it ended; the failure is then passed on as the exit code.
    const long long steps = chain::scenario_steps(ctx.params(), ctx.scenario());
    const std::filesystem::path out(out_dir);
    p->record.open(out);
    nlohmann::json end{{"reason", "completed"}, {"detail", ""}, {"exit_code", 0}};
    std::exception_ptr failure;
    bool completed = false;
    auto start = std::chrono::steady_clock::now();
    try {
      // Start only when every service is matched and ready, so that no sample of step 0 is lost.
      const auto names = expected_services(expect, n);
      const double timeout_s = ctx.peer_timeout_s();
      if (ctx.wait_ready() && p->wait_for([&] { return std::all_of(names.begin(), names.end(), [&](const std::string& s) {
                                   auto it = p->service_state.find(s);
                                   return it != p->service_state.end() && it->second >= uint8_t(runtime::ServiceState::ready); }); },
                                   timeout_s, [&] {
                                     std::string missing;
                                     for (const auto& s : names) if (!p->service_state.count(s)) missing += (missing.empty() ? "" : ", ") + s;
                                     return "services not ready after " + std::to_string(timeout_s) + " s: " + missing;
                                   })) {
        ctx.set_state(runtime::ServiceState::running);
        start = std::chrono::steady_clock::now();
        completed = ctx.mode() == runtime::Mode::lockstep ? p->run_lockstep(steps, timeout_s) : p->run_realtime(steps);
      }
      if (!completed) {
        // Stopped before the end: by a signal (the runner stops the system when another
        // service failed, or it was interrupted), or by a stop request.
        const int sig = runtime::stop_signal();
        const std::string name = sig ? std::string("SIG") + sigabbrev_np(sig) : std::string();
        end = {{"reason", sig ? "signal" : "stopped"},
               {"detail", (sig ? "stopped by " + name : std::string("stop requested")) + " after " +
                              std::to_string(p->record.log().summary().steps) + " of " + std::to_string(steps) + " steps"},
               {"exit_code", 0}};
        if (sig) end["signal"] = name;
      }
    } catch (const std::exception& e) {
      const int code = runtime::exit_code_of(e);
      end = {{"reason", code == 3 ? "peer-timeout" : "error"}, {"detail", e.what()}, {"exit_code", code}};
      failure = std::current_exception();
    }
    end["steps_flown"] = p->record.log().summary().steps;
    end["steps_planned"] = steps;
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // The clock's own figures, and the plant's tallies.
    nlohmann::json timing = nlohmann::json::object();
    nlohmann::json extra = nlohmann::json::object();
    {
      std::lock_guard lock(p->mutex);
      if (ctx.mode() == runtime::Mode::realtime) {
        const auto lat = runtime::summarize_latencies(p->latencies_ns);
        timing["state_to_rotor_cmd_latency_us"] = {{"p50", lat.p50_us}, {"p99", lat.p99_us}, {"p99_9", lat.p999_us}, {"max", lat.max_us},
                                                   {"mean", lat.mean_us}, {"samples", lat.samples},
                                                   {"percentiles", lat.percentiles_us}};
        timing["deadline_misses"] = p->deadline_misses;
        timing["late_commands"] = p->late_commands;
        timing["missing_commands"] = p->missing_commands;
        timing["overruns"] = p->clock ? p->clock->overruns() : 0;   // times the clock resumed from now
        nlohmann::json stalls = nlohmann::json::array();
        for (const auto& [step, behind_ns] : p->clock ? p->clock->stalls() : std::vector<runtime::PeriodicClock::Stall>{}) {
          stalls.push_back({{"step", step}, {"t_s", static_cast<double>(step) / ctx.params().control.rate_hz},
                            {"behind_ms", static_cast<double>(behind_ns) / 1e6}});
        }
        timing["stalls"] = stalls;   // the first PeriodicClock::kStallsKept overruns
        timing["rate_hz"] = ctx.params().control.rate_hz;
      }
      extra["missing_rotor_commands"] = p->missing_commands;
      // Rejected input samples per service (the last heartbeat of each, the plant's own now).
      nlohmann::json rejected(p->rejected_by_service);
      rejected[ctx.name()] = ctx.samples_rejected();
      extra["samples_rejected"] = rejected;
      if (live_push) {
        const auto& live = p->live_push.counts();
        extra["live_push"] = {{"commands", live.commands}, {"limited", live.limited}, {"rejected", live.rejected},
                              {"last_rejection", p->live_last_rejection}, {"sources", p->live_sources},
                              {"impulse_ns", chain::to_array(live.impulse_ns)}};
      }
    }
    p->record.write(end, wall_s, timing, extra);
    if (failure) {
      ctx.log().error("flight ended early ({}): {} of {} steps recorded in {}", end["reason"].get<std::string>(),
                      p->record.log().summary().steps, steps, out.string());
      std::rethrow_exception(failure);
    }
    ctx.log().info("flight {}: {} steps in {:.2f} s", end["reason"].get<std::string>(), p->record.log().summary().steps, wall_s);
  });
}
