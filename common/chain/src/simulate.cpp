#include "tandem/chain/simulate.hpp"

#include <cmath>
#include <deque>
#include <memory>
#include <optional>

#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/chain/lost_uav.hpp"
#include "tandem/chain/stages.hpp"

namespace tandem::chain {

long long scenario_steps(const control::Params& params, const control::Scenario& scenario) {
  return std::llround(scenario.duration_s * params.control.rate_hz);
}

namespace {

/// One topic between a writer and its readers: stamps the writer's seq, applies the topic's
/// faults (one decision per sample, which every reader of the distributed system makes alike)
/// and delivers the samples at the step they arrive, in order.
template <class T>
class Link {
 public:
  Link(const std::string& topic, const FaultSchedule* faults, const SimulationOptions& options, const control::Params& params)
      : realtime_(options.realtime),
        period_ms_(1000.0 * params.control.dt_s()),
        lockstep_timeout_ms_(lockstep_wait_ms(options.lockstep_input_timeout_ms, first_waiter_of(topic))) {
    if (faults) {
      for (const TopicFault& f : faults->topics) {
        if (f.topic == topic) fault_ = &f;
      }
    }
  }
  /// Publishes at step k; `key` is the instance's key for keyed topics (each writer has its own seq).
  void publish(T sample, long long k, std::uint64_t writer = 0, long long key = -1) {
    if (writer >= seq_.size()) seq_.resize(writer + 1, 0);
    sample.header.seq = ++seq_[writer];
    long long due = k;
    if (fault_) {
      const SampleFate fate = fault_->fate(sample.header.step, sample.header.seq, key);
      if (fate.dropped) return;
      if (fate.corrupted) {
        ++rejected_;
        return;
      }
      if (fate.delay_ms > 0.0) {
        due += realtime_ ? static_cast<long long>(std::ceil(fate.delay_ms / period_ms_ - 1e-9))
                         : (fate.delay_ms >= lockstep_timeout_ms_ ? 1 : 0);
      }
    }
    // Never before the previous sample: order is kept (as the bus's delay queue keeps it).
    if (!pending_.empty()) due = std::max(due, pending_.back().first);
    pending_.emplace_back(due, sample);
  }
  /// The samples that have arrived by step k, oldest first.
  template <class F>
  void deliver(long long k, F&& on_sample) {
    while (!pending_.empty() && pending_.front().first <= k) {
      on_sample(pending_.front().second);
      pending_.pop_front();
    }
  }
  long long rejected() const { return rejected_; }

 private:
  bool realtime_;
  double period_ms_, lockstep_timeout_ms_;
  const TopicFault* fault_ = nullptr;
  std::vector<std::uint64_t> seq_;
  std::deque<std::pair<long long, T>> pending_;
  long long rejected_ = 0;
};

/// Whether a service runs at a step, and when it comes back as a new instance.
class Outages {
 public:
  Outages(const FaultSchedule* faults, const std::string& service) {
    if (!faults) return;
    for (const ServiceOutage& o : faults->outages) {
      if (o.service == service) outages_.push_back(&o);
    }
  }
  bool up(long long k) const {
    for (const ServiceOutage* o : outages_) {
      if (k >= o->from_step && k < o->until_step) return false;
    }
    return true;
  }
  /// True at the first step of a new instance (after a restart).
  bool restarts_at(long long k) const {
    for (const ServiceOutage* o : outages_) {
      if (o->new_instance && o->until_step == k) return true;
    }
    return false;
  }

 private:
  std::vector<const ServiceOutage*> outages_;
};

/// A reader's inbox in the simulator: the newest sample and the one of the current step.
template <class T>
struct Inbox {
  std::optional<T> newest;
  std::optional<T> of_step;
  void take(const T& sample, long long k) {
    if (!newest || sample.header.step > newest->header.step) newest = sample;
    if (sample.header.step == k) of_step = sample;
  }
  void next_step() { of_step.reset(); }
};

}  // namespace

SimulationRun simulate(const control::Params& params, const control::Scenario& scenario, const SimulationOptions& options) {
  const bool rt = options.realtime;
  const FaultSchedule* faults = options.faults && !options.faults->empty() ? options.faults : nullptr;
  PlantStage plant(params, scenario);
  const int n = params.plant.vehicle.uav_count();

  // The services, each with its failsafe (re-created by a restart).
  auto bridge = std::make_unique<ForceBridgeStage>(params);
  auto admittance = std::make_unique<AdmittanceFailsafe>(params, scenario, rt);
  auto position = std::make_unique<PositionStage>(params);
  auto reference_fs = std::make_unique<ReferenceFailsafe>(params, rt);
  auto lost_uav = std::make_unique<LostUavLanding>(params);
  const AttitudeStage attitude(params);
  const AllocatorStage allocator(params);
  std::vector<std::unique_ptr<AgentFailsafe>> agents;
  for (int i = 1; i <= n; ++i) agents.push_back(std::make_unique<AgentFailsafe>(params, i, rt));
  CommandHold hold(params, n, rt);

  std::vector<std::string> agent_names;
  for (int i = 1; i <= n; ++i) agent_names.push_back("agent-" + std::to_string(i));
  const Outages bridge_out(faults, "force-bridge"), admittance_out(faults, "admittance"), position_out(faults, "position-ctrl"),
      attitude_out(faults, "attitude-ctrl"), allocator_out(faults, "allocator");
  std::vector<Outages> agent_out;
  for (const std::string& name : agent_names) agent_out.emplace_back(faults, name);

  Link<msg::HumanWrench> wrench_link("tandem/human_wrench", faults, options, params);
  Link<msg::Reference> reference_link("tandem/reference", faults, options, params);
  Link<msg::AttitudeSetpoint> setpoint_link("tandem/setpoint", faults, options, params);
  Link<msg::WrenchCmd> wrench_cmd_link("tandem/wrench_cmd", faults, options, params);
  Link<msg::Allocation> allocation_link("tandem/allocation", faults, options, params);
  Link<msg::RotorCmd> rotor_link("tandem/rotor_cmd", faults, options, params);

  // What each reader has received. The plant reads the telemetry for the flight record.
  Inbox<msg::HumanWrench> admittance_in, position_wrench;
  std::vector<Inbox<msg::HumanWrench>> agent_wrench(static_cast<std::size_t>(n));
  Inbox<msg::Reference> position_in, plant_reference;
  Inbox<msg::AttitudeSetpoint> attitude_in, plant_setpoint;
  Inbox<msg::WrenchCmd> allocator_in, plant_wrench;
  std::vector<Inbox<msg::Allocation>> agent_in(static_cast<std::size_t>(n));
  std::vector<Inbox<msg::RotorCmd>> plant_rotor(static_cast<std::size_t>(n));
  // What the plant keeps for a restarted service (docs/failsafe.md, "Restart with state").
  std::optional<msg::Reference> kept_reference;   // the newest the plant received: the admittance's state
  std::optional<control::Vec3> kept_kv;
  std::optional<msg::BridgeState> kept_tare;

  SimulationRun run{FlightLog(params, scenario), {}, {}, {}};
  // Looked up once: the step loop writes through these (std::map keeps them valid).
  long long& bridge_answered = run.last_answered_step["force-bridge"] = -1;
  long long& admittance_answered = run.last_answered_step["admittance"] = -1;
  long long& position_answered = run.last_answered_step["position-ctrl"] = -1;
  long long& attitude_answered = run.last_answered_step["attitude-ctrl"] = -1;
  long long& allocator_answered = run.last_answered_step["allocator"] = -1;
  std::vector<long long*> agent_answered;
  for (const std::string& s : agent_names) agent_answered.push_back(&(run.last_answered_step[s] = -1));
  const auto report = [&run](const std::string& service, TransitionLog& log) {
    for (Transition& t : log.take()) run.events.push_back({service, std::move(t)});
  };

  const long long steps = scenario_steps(params, scenario);
  std::vector<const msg::RotorCmd*> this_step(static_cast<std::size_t>(n)), newest(static_cast<std::size_t>(n));
  msg::Reference recorded_reference;
  msg::AttitudeSetpoint recorded_setpoint;
  msg::WrenchCmd recorded_wrench;
  std::vector<msg::RotorCmd> applied_before;   // who flew the step before (the state says so)
  for (long long k = 0; k < steps; ++k) {
    msg::PlantState state = plant.state_message();
    stamp_applied_modes(state, applied_before);
    // A UAV whose agent is lost flies its held command: the state says so, with its wrench.
    for (int i = 0; i < n; ++i) {
      if (hold.established(i) && !hold.live(i)) plant.mark_held(state, i);
    }
    const std::vector<msg::FtRaw>& readings = plant.sensor_messages(state);

    // Restarts of the wrench's readers that follow the person come first: the new instance
    // receives this step's wrench.
    if (position_out.restarts_at(k)) {
      position = std::make_unique<PositionStage>(params);
      reference_fs = std::make_unique<ReferenceFailsafe>(params, rt);
      lost_uav = std::make_unique<LostUavLanding>(params);
      position_in = {};
      position_wrench = {};
      if (kept_kv) {
        control::PositionControllerState c;
        c.kv_hat = *kept_kv;
        control::CommandFilterState f;
        f.value = to_vec3(state.attitude_rad);
        f.rate = to_vec3(state.euler_rate_radps);
        position->restore(c, f);
      }
    }
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (!agent_out[u].restarts_at(k)) continue;
      agents[u] = std::make_unique<AgentFailsafe>(params, i + 1, rt);
      agent_wrench[u] = {};
    }

    // Force bridge.
    if (bridge_out.restarts_at(k)) {
      bridge = std::make_unique<ForceBridgeStage>(params);
      if (kept_tare) bridge->restore(*kept_tare);
    }
    if (bridge_out.up(k)) {
      const bool tared = bridge->tared();
      wrench_link.publish(bridge->step(readings, state), k);
      if (!tared && bridge->tared()) kept_tare = bridge->tare_message(k);
      bridge_answered = k;
    }

    // Admittance.
    if (admittance_out.restarts_at(k)) {
      admittance = std::make_unique<AdmittanceFailsafe>(params, scenario, rt);
      if (kept_reference) admittance->resume(*kept_reference);
      if (kept_tare) admittance->restore_tare(*kept_tare);
    }
    admittance_in.next_step();
    position_wrench.next_step();
    for (auto& in : agent_wrench) in.next_step();
    std::vector<msg::HumanWrench> arrived_wrenches;
    // The wrench's readers: the admittance, and the failsafes that follow the person (the
    // position controller's coast, the agents' local controller).
    wrench_link.deliver(k, [&](const msg::HumanWrench& w) {
      if (position_out.up(k)) {
        position_wrench.take(w, k);
        reference_fs->saw_wrench(w.header.step);
      }
      for (std::size_t i = 0; i < agent_wrench.size(); ++i) {
        if (!agent_out[i].up(k)) continue;
        agent_wrench[i].take(w, k);
        agents[i]->saw_wrench(w.header.step);
      }
      if (!admittance_out.up(k)) return;   // a stopped process's samples are lost with it (best effort)
      admittance_in.take(w, k);
      arrived_wrenches.push_back(w);
    });
    if (admittance_out.up(k)) {
      admittance->observe(readings, state);
      for (const auto& w : arrived_wrenches) admittance->saw_wrench(w.header.step);
      admittance->evaluate(k);
      const auto publish_reference = [&](const msg::Reference& r) {
        reference_link.publish(r, k);
        admittance_answered = r.header.step;
      };
      if (!rt) {
        publish_reference(admittance->produce(admittance_in.of_step ? &*admittance_in.of_step : nullptr, state, false));
      } else {
        for (const auto& w : arrived_wrenches) {
          if (w.header.step > admittance->done_step()) publish_reference(admittance->produce(&w, state, true));
        }
        if (!admittance->live()) publish_reference(admittance->produce(nullptr, state, true));
      }
      report("admittance", admittance->transitions());
    }

    // Position controller.
    position_in.next_step();
    plant_reference.next_step();
    reference_link.deliver(k, [&](const msg::Reference& r) {
      plant_reference.take(r, k);
      if (!kept_reference || r.header.step > kept_reference->header.step) kept_reference = r;
      if (!position_out.up(k)) return;
      position_in.take(r, k);
      reference_fs->saw_reference(r.header.step);
    });
    if (position_out.up(k)) {
      const msg::Reference* of_step = !rt && position_in.of_step ? &*position_in.of_step : nullptr;
      const msg::HumanWrench* wrench = !rt ? (position_wrench.of_step ? &*position_wrench.of_step : nullptr)
                                           : (position_wrench.newest ? &*position_wrench.newest : nullptr);
      const auto r = reference_fs->select(k, of_step, position_in.newest ? &*position_in.newest : nullptr, wrench);
      report("position-ctrl", reference_fs->transitions());
      if (r) {
        const msg::Reference flown = lost_uav->step(*r, state);
        report("position-ctrl", lost_uav->transitions());
        setpoint_link.publish(position->step(flown, state), k);
        kept_kv = position->controller_state().kv_hat;
        position_answered = k;
      }
    }

    // Attitude controller: step k from setpoint k (lockstep), or the newest setpoint (realtime).
    attitude_in.next_step();
    plant_setpoint.next_step();
    bool new_setpoint = false;
    setpoint_link.deliver(k, [&](const msg::AttitudeSetpoint& sp) {
      plant_setpoint.take(sp, k);
      if (!attitude_out.up(k)) return;
      attitude_in.take(sp, k);
      new_setpoint = true;
    });
    if (attitude_out.up(k)) {
      const msg::AttitudeSetpoint* sp = !rt ? (attitude_in.of_step ? &*attitude_in.of_step : nullptr)
                                            : (new_setpoint ? &*attitude_in.newest : nullptr);
      if (sp) {
        wrench_cmd_link.publish(attitude.step(*sp, state), k);
        attitude_answered = k;
      }
    }

    // Allocator.
    allocator_in.next_step();
    plant_wrench.next_step();
    bool new_wrench = false;
    wrench_cmd_link.deliver(k, [&](const msg::WrenchCmd& w) {
      plant_wrench.take(w, k);
      if (!allocator_out.up(k)) return;
      allocator_in.take(w, k);
      new_wrench = true;
    });
    if (allocator_out.up(k)) {
      const msg::WrenchCmd* w = !rt ? (allocator_in.of_step ? &*allocator_in.of_step : nullptr)
                                    : (new_wrench ? &*allocator_in.newest : nullptr);
      if (w) {
        // Each UAV's slice has its own writer (topics tandem/allocation/uav<i>), hence its own seq.
        for (const msg::Allocation& a : allocator.step(*w)) allocation_link.publish(a, k, a.uav_id - 1u, a.uav_id);
        allocator_answered = k;
      }
    }

    // Agents.
    for (auto& in : agent_in) in.next_step();
    std::vector<std::vector<msg::Allocation>> arrived_allocations(static_cast<std::size_t>(n));
    allocation_link.deliver(k, [&](const msg::Allocation& a) {
      if (a.uav_id < 1 || a.uav_id > n) return;
      const std::size_t i = a.uav_id - 1;
      if (!agent_out[i].up(k)) return;
      agent_in[i].take(a, k);
      arrived_allocations[i].push_back(a);
    });
    for (int i = 0; i < n; ++i) {
      const std::size_t u = static_cast<std::size_t>(i);
      if (!agent_out[u].up(k)) continue;
      AgentFailsafe& agent = *agents[u];
      for (const auto& a : arrived_allocations[u]) agent.saw_allocation(a.header.step);
      const auto publish_command = [&](const msg::RotorCmd& c) {
        rotor_link.publish(c, k, u, c.uav_id);
        *agent_answered[u] = k;
      };
      const Inbox<msg::HumanWrench>& wrench_in = agent_wrench[u];
      const msg::HumanWrench* wrench = !rt ? (wrench_in.of_step ? &*wrench_in.of_step : nullptr)
                                           : (wrench_in.newest ? &*wrench_in.newest : nullptr);
      if (const auto local = agent.decide(state, wrench)) {
        publish_command(*local);
      } else if (!rt) {
        publish_command(agent_in[u].of_step ? agent.command(*agent_in[u].of_step, k) : agent.hold(k));
      } else {
        for (const auto& a : arrived_allocations[u]) {
          if (agent.mode() == AgentMode::normal || agent.mode() == AgentMode::handback) publish_command(agent.command(a, a.header.step));
        }
      }
      report(agent_names[u], agent.transitions());
    }

    // Plant: this step's commands (realtime: those for this state), a missing one held.
    for (auto& in : plant_rotor) in.next_step();
    rotor_link.deliver(k, [&](const msg::RotorCmd& c) {
      if (c.uav_id >= 1 && c.uav_id <= n) plant_rotor[c.uav_id - 1].take(c, k);
    });
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
      this_step[i] = plant_rotor[i].of_step ? &*plant_rotor[i].of_step : nullptr;
      newest[i] = plant_rotor[i].newest ? &*plant_rotor[i].newest : nullptr;
    }
    const std::vector<msg::RotorCmd> commands = hold.apply(k, this_step, newest);
    applied_before = commands;
    report("plant", hold.transitions());
    // The flight record repeats the last known telemetry when a step's is missing.
    if (plant_reference.newest) recorded_reference = plant_reference.of_step ? *plant_reference.of_step : *plant_reference.newest;
    if (plant_setpoint.newest) recorded_setpoint = plant_setpoint.of_step ? *plant_setpoint.of_step : *plant_setpoint.newest;
    if (plant_wrench.newest) recorded_wrench = plant_wrench.of_step ? *plant_wrench.of_step : *plant_wrench.newest;
    run.log.record({state, recorded_reference, recorded_setpoint, recorded_wrench, commands, plant.human_force()});
    plant.apply(commands);
    if (options.progress && k % 1000 == 0) options.progress(k, steps);
  }
  const auto count = [&run](const char* service, long long rejected) {
    if (rejected > 0) run.rejected[service] += rejected;
  };
  count("admittance", wrench_link.rejected());
  count("position-ctrl", reference_link.rejected());
  count("attitude-ctrl", setpoint_link.rejected());
  count("allocator", wrench_cmd_link.rejected());
  count("agents", allocation_link.rejected());
  count("plant", rotor_link.rejected());
  return run;
}

FlightLog simulate(const control::Params& params, const control::Scenario& scenario,
                   const std::function<void(long long, long long)>& progress) {
  SimulationOptions options;
  options.progress = progress;
  return simulate(params, scenario, options).log;
}

}  // namespace tandem::chain
