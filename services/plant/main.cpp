// tandem-plant: integrates the dynamics from every agent's rotor commands, applies the
// scenario's human force, publishes the state and each force-torque sensor's raw reading, and
// writes the flight's trajectory.csv and summary.json. Lockstep: step k -> k+1 once every
// input of step k is in. Realtime: steps on the wall clock and measures the chain's latency.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/flight_log.hpp"
#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/chain/simulate.hpp"
#include "tandem/chain/stages.hpp"
#include "tandem/control/live_push.hpp"
#include "tandem/runtime/chain_timing.hpp"
#include "tandem/runtime/flight_record.hpp"
#include "tandem/runtime/outputs.hpp"
#include "tandem/runtime/periodic_clock.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/service_roster.hpp"
#include "tandem/runtime/state_store.hpp"
#include "tandem/runtime/step_inbox.hpp"
#include "tandem/runtime/telemetry_input.hpp"

using namespace tandem;
namespace topics = runtime::topics;

namespace {
struct Plant {
  Plant(runtime::ServiceContext& ctx, int n)
      : ctx(ctx), n(n), stage(ctx.params(), ctx.scenario()), record(ctx.params(), ctx.scenario(), ctx.mode()), rotors(n),
        // The state's readers: force bridge, admittance, position and attitude controllers, n agents.
        latest_cmd(n), state_out(ctx.publisher<msg::PlantState>(topics::state, 4 + n)),
        // The readings' readers: the bridge and the admittance (its own estimate).
        ft_out(ctx.publisher<msg::FtRaw>(topics::ft_raw, 2)), timing(n),
        hold(ctx.params(), n, ctx.mode() == runtime::Mode::realtime), states(ctx),
        live_push(ctx.params().plant.live_push, ctx.params().control.dt_s()) {}

  template <class T>
  void keep(runtime::TelemetryInput<T>& input, const T& sample, const std::string& topic) {
    std::lock_guard lock(mutex);
    if (!input.put(sample, ctx.mode() == runtime::Mode::lockstep) && !failsafe_seen) {
      ctx.reject(topic, "stale or repeated step " + std::to_string(sample.header.step));
    }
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
      timing.command_arrived(c.header.step, runtime::wall_clock_ns());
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
    roster.heard(hb.service, hb.state, hb.samples_rejected, std::chrono::steady_clock::now());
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
    {
      std::lock_guard lock(mutex);
      timing.state_published(s.header.step, runtime::wall_clock_ns());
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
    std::vector<const msg::RotorCmd*> this_step(n), newest(n);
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
        return refs.ready(k) && setpoints.ready(k) && wrenches.ready(k);
      };
      // Until every input was fresh once, wait as long as for peers (start-up may be slow).
      bool established = true;
      for (int i = 0; i < n; ++i) established = established && hold.established(i);
      established = established && refs.established() && setpoints.established() && wrenches.established();
      const auto deadline = std::chrono::steady_clock::now() +
                            (established ? std::chrono::duration_cast<std::chrono::steady_clock::duration>(input_timeout)
                                         : std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s)));
      while (!in_or_lost() && !ctx.stop_requested() && cv.wait_until(lock, deadline) != std::cv_status::timeout) {}
      if (ctx.stop_requested()) return false;
      const auto got = rotors.take_available(k);
      const msg::Reference r = refs.take(k);
      const msg::AttitudeSetpoint sp = setpoints.take(k);
      const msg::WrenchCmd w = wrenches.take(k);
      if (!refs.live() || !setpoints.live() || !wrenches.live()) failsafe_seen = true;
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
      sim_clock.publish(k + 1, ctx.params().control.dt_s());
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
        int late = 0, missing = 0;
        for (int i = 0; i < n; ++i) {
          const bool on_time = latest_cmd[i] && latest_cmd[i]->header.step == k - 1;
          this_step[i] = on_time ? &*latest_cmd[i] : nullptr;
          newest[i] = latest_cmd[i] ? &*latest_cmd[i] : nullptr;
          if (!on_time) ++(latest_cmd[i] ? late : missing);
        }
        timing.step_decided(late, missing);
        cmds = hold.apply(k, this_step, newest);
        r = refs.newest();
        sp = setpoints.newest();
        w = wrenches.newest();
      }
      report_hold_transitions();
      record.record({s, r, sp, w, cmds, stage.human_force()});
      apply(cmds);
      sim_clock.publish(k, ctx.params().control.dt_s());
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
  // The telemetry the flight record repeats when it is missing: the failsafes' freshness rule.
  runtime::InputLiveness freshness() const { return chain::failsafe_liveness(ctx.params(), false, chain::Flapping::hand_back); }
  runtime::TelemetryInput<msg::Reference> refs{freshness()};
  runtime::TelemetryInput<msg::AttitudeSetpoint> setpoints{freshness()};
  runtime::TelemetryInput<msg::WrenchCmd> wrenches{freshness()};
  std::vector<std::optional<msg::RotorCmd>> latest_cmd;
  runtime::ServiceRoster roster;

  /// The agent of UAV i (0-based) is running: its heartbeat (every 100 ms) is recent (mutex held).
  bool agent_alive(int i) const {
    return roster.alive("agent-" + std::to_string(i + 1), std::chrono::steady_clock::now(), std::chrono::milliseconds(300));
  }
  bool failsafe_seen = false;   // from then on late samples are expected, not rejected
  runtime::SimClockFile sim_clock = runtime::SimClockFile::from_environment();
  runtime::Publisher<msg::PlantState> state_out;
  runtime::Publisher<msg::FtRaw> ft_out;
  runtime::ChainTiming timing;   // realtime
  uint64_t missing_commands = 0;   // lockstep: the hold-command's count
  std::optional<runtime::PeriodicClock> clock;   // realtime
  std::vector<msg::RotorCmd> applied;   // the commands of the step before
  chain::CommandHold hold;   // a lost agent's UAV keeps its last command (hold-command)
  double pace = 0.0;   // lockstep: at most this many times real time; 0 unpaced
  runtime::RestartStateStore states;    // what a restarted service resumes from
  control::LivePush live_push;   // under the mutex, like the two below
  std::string live_last_rejection;
  std::set<std::string> live_sources;
};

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
      p->keep(p->refs, r, topics::reference);
    });
    ctx.subscribe<msg::AttitudeSetpoint>(topics::setpoint, 1, [p](const msg::AttitudeSetpoint& s, const bus::SampleInfo&) { p->keep(p->setpoints, s, topics::setpoint); });
    ctx.subscribe<msg::WrenchCmd>(topics::wrench_cmd, 1, [p](const msg::WrenchCmd& w, const bus::SampleInfo&) { p->keep(p->wrenches, w, topics::wrench_cmd); });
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
      const char* recorder = std::getenv("TANDEM_RECORDER");
      const auto names = runtime::expected_services(expect, n, recorder ? recorder : "");
      const double timeout_s = ctx.peer_timeout_s();
      if (ctx.wait_ready() && p->wait_for([&] { return p->roster.all_ready(names); }, timeout_s, [&] {
            return "services not ready after " + std::to_string(timeout_s) + " s: " + p->roster.unheard(names);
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
      const bool realtime = ctx.mode() == runtime::Mode::realtime;
      if (realtime) timing = p->timing.to_json(p->clock ? &*p->clock : nullptr, ctx.params().control.rate_hz);
      extra["missing_rotor_commands"] = realtime ? p->timing.missing_commands() : p->missing_commands;
      // Rejected input samples per service (the last heartbeat of each, the plant's own now).
      nlohmann::json rejected(p->roster.samples_rejected());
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
