#include "tandem/chain/failsafe.hpp"

#include <algorithm>
#include <cmath>

namespace tandem::chain {

namespace {
const std::string kAllocation = "tandem/allocation";
const std::string kState = "tandem/state";
const std::string kReference = "tandem/reference";
const std::string kHumanWrench = "tandem/human_wrench";
const std::string kRotorCmd = "tandem/rotor_cmd";
// Realtime: a gap longer than this is a loss, handled as such, not caught up.
constexpr long long kMaxCatchUpSteps = 100;
// A failsafe descent ends this far below the ground, so that the system really touches down
// (as the mission's landing and the agents' local controller do).
constexpr double kBelowGroundM = 0.05;

// The last reference carried forward to `step` with its own velocity and acceleration (a
// missing sample, not yet a lost input: the vehicle goes on as it was going instead of being
// asked to stop dead for the periods until the loss is declared).
msg::Reference extrapolate(const msg::Reference& last, long long step, double dt_s) {
  msg::Reference r = last;
  const double t = static_cast<double>(std::max<long long>(0, step - last.header.step)) * dt_s;
  for (int i = 0; i < 3; ++i) {
    r.position_m[i] += last.velocity_mps[i] * t + 0.5 * last.accel_mps2[i] * t * t;
    r.velocity_mps[i] += last.accel_mps2[i] * t;
  }
  r.header.step = step;
  return r;
}
}  // namespace

InputLiveness failsafe_liveness(const control::Params& params, bool realtime, Flapping flapping) {
  const auto latch = flapping == Flapping::hand_back
                         ? 0LL
                         : static_cast<long long>(std::llround(params.control.failsafe.flap_latch_s * params.control.rate_hz));
  return InputLiveness(params.control.stale_after_periods(realtime), params.control.failsafe.handback_fresh_inputs, 1, latch);
}

Transition hold_command_transition(long long step, int uav_id, const LivenessTransition& t) {
  const auto [from, to] = t.now_live ? std::pair(FailsafeMode::hold_command, FailsafeMode::normal)
                                     : std::pair(FailsafeMode::normal, FailsafeMode::hold_command);
  return {step, kRotorCmd + " uav " + std::to_string(uav_id), from, to, t.reason};
}

// ---------------------------------------------------------------- agent

AgentFailsafe::AgentFailsafe(const control::Params& params, int uav_id, bool realtime)
    : fs_(params.control.failsafe),
      stage_(params, uav_id),
      local_(params, uav_id),
      uav_count_(params.plant.vehicle.uav_count()),
      watchdog_(fs_),
      allocation_live_(failsafe_liveness(params, realtime)),
      wrench_(params, realtime) {}

void AgentFailsafe::transition(long long step, AgentMode to, const std::string& input, const std::string& reason) {
  if (to == mode_) return;
  transitions_.add({step, input, mode_, to, reason});
  mode_ = to;
}

std::optional<msg::RotorCmd> AgentFailsafe::decide(const msg::PlantState& state, const msg::HumanWrench* wrench) {
  state_ = state;
  const long long k = state.header.step;
  wrench = wrench_.at(k, wrench);
  const auto local = [&] { return mode_ == AgentMode::emergency || mode_ == AgentMode::ready; };
  // The agents' local controllers must be one controller: each agent applies its slice of its
  // own controller's allocation, and two controllers that differ by one step of anchoring
  // fight each other over the roll axis until the vehicle rolls over (measured: 146 deg, a
  // 4 N push along y). So every agent anchors at the same state — the first one that shows a
  // UAV off the chain (control_mode != 0; an agent that engaged before it, on a state with
  // control_mode 0, anchors again there) — steps it every step while it is engaged, and
  // disengages only once the whole vehicle is back on the chain (control_mode 0).
  if (local_.engaged() && state.control_mode == 0 && mode_ == AgentMode::normal) local_.disengage();
  if (local_.engaged() && provisional_anchor_ && state.control_mode != 0) {
    local_.engage(state);
    provisional_anchor_ = false;
  }
  const auto engage = [&](AgentMode to, const std::string& reason) {
    if (!local_.engaged()) {
      local_.engage(state);
      provisional_anchor_ = state.control_mode == 0;
    }
    transition(k, to, kAllocation, reason);
  };
  if (!local()) {
    if (const auto why = watchdog_.check(to_vec3(state.attitude_rad), to_vec3(state.body_rate_radps))) {
      lost_control_ = true;   // latched: the chain cannot fly this vehicle, land instead
      engage(AgentMode::emergency, *why);
    }
  }
  if (const auto t = allocation_live_.evaluate(k)) {
    if (!t->now_live && mode_ != AgentMode::emergency) {
      engage(AgentMode::emergency, t->reason);
    } else if (t->now_live && mode_ == AgentMode::emergency && !lost_control_) {
      transition(k, AgentMode::ready, kAllocation, t->reason);
    }
  }
  // The vehicle is one: when another UAV flies its local controller, this agent joins it (a
  // UAV on the chain and one on its local controller would fight), ready to hand back at once
  // if its own allocation is live; the ready agents hand back together, once no UAV is on its
  // local controller for its own sake any more.
  const auto others = [&](RotorMode m) {
    for (int j = 0; j < static_cast<int>(state.uav_mode.size()) && j < uav_count_; ++j) {
      if (j != uav_id() - 1 && state.uav_mode[static_cast<std::size_t>(j)] == static_cast<std::uint8_t>(m)) return j + 1;
    }
    return 0;
  };
  const int engaged_other = others(RotorMode::emergency);
  const int local_other = engaged_other ? engaged_other : others(RotorMode::ready);
  if (!local() && local_other && mode_ != AgentMode::state_lost) {
    const bool live = allocation_live_.live() && !lost_control_;
    engage(live ? AgentMode::ready : AgentMode::emergency,
           "UAV " + std::to_string(local_other) + " flies its local controller: joining it");
  }
  if (mode_ == AgentMode::ready && !engaged_other) {
    blend_step_ = 0;
    transition(k, AgentMode::handback, kAllocation, "every UAV's allocation is back");
  }
  local_slice_.reset();
  if (local_.engaged()) local_slice_ = local_.step(state, wrench);
  if (!local()) return std::nullopt;
  return publishable(stage_.step(*local_slice_), k, mode_ == AgentMode::ready ? RotorMode::ready : RotorMode::emergency);
}

msg::RotorCmd AgentFailsafe::command(const msg::Allocation& allocation, long long step) {
  msg::Allocation applied = allocation;
  const bool handing_back = mode_ == AgentMode::handback;
  if (handing_back && state_) {
    // Bumpless: blend from the local controller's command to the chain's.
    const double alpha = static_cast<double>(++blend_step_) / fs_.handback_blend_steps;
    if (local_slice_) applied = blend(*local_slice_, allocation, alpha);
    // The local controller keeps running until every agent is back (decide()).
    if (blend_step_ >= fs_.handback_blend_steps) transition(step, AgentMode::normal, kAllocation, "blend complete");
  }
  return publishable(stage_.step(applied), step, handing_back ? RotorMode::handback : RotorMode::normal);
}

msg::RotorCmd AgentFailsafe::hold(long long step) {
  const msg::RotorCmd c = last_cmd_.value_or(stage_.step(msg::Allocation{}));
  return publishable(c, step, static_cast<RotorMode>(c.mode));
}

void AgentFailsafe::state_lost(long long step, const std::string& reason) {
  if (mode_ == AgentMode::state_lost) return;
  before_state_loss_ = mode_ == AgentMode::handback ? AgentMode::normal : mode_;
  transition(step, AgentMode::state_lost, kState, reason);
  state_lost_cmd_ = last_cmd_.value_or(stage_.step(msg::Allocation{}));
}

msg::RotorCmd AgentFailsafe::state_loss_command(double since_loss_s) {
  const double scale = control::state_loss_speed_scale(fs_, since_loss_s);
  msg::RotorCmd c = state_lost_cmd_;
  for (double& w : c.rotor_speed_radps) w *= scale;
  if (scale == 0.0) rotors_stopped_ = true;
  return publishable(c, c.header.step, scale == 1.0 ? RotorMode::hold : RotorMode::ramp_down);
}

void AgentFailsafe::state_returned(long long step) {
  if (mode_ != AgentMode::state_lost) return;
  transition(step, before_state_loss_, kState, "the plant state returned");
}

msg::RotorCmd AgentFailsafe::publishable(msg::RotorCmd c, long long step, RotorMode m) {
  c.header.step = step;
  c.mode = static_cast<std::uint8_t>(m);
  if (mode_ != AgentMode::state_lost) last_cmd_ = c;
  return c;
}

// ---------------------------------------------------------------- position's reference

ReferenceFailsafe::ReferenceFailsafe(const control::Params& params, bool realtime)
    : live_(failsafe_liveness(params, realtime)),
      wrench_(params, realtime),
      coast_(params),
      dt_(params.control.dt_s()),
      hold_s_(params.control.failsafe.emergency_hold_s),
      descent_(params.control.failsafe.emergency_descent_speed_mps, params.control.dt_s()) {}

std::optional<msg::Reference> ReferenceFailsafe::select(long long step, const msg::Reference* this_step,
                                                        const msg::Reference* newest, const msg::HumanWrench* wrench) {
  wrench = wrench_.at(step, wrench);
  if (const auto t = live_.evaluate(step)) {
    if (!t->now_live) {
      transitions_.add({step, kReference, mode_, FailsafeMode::follow_person, t->reason});
      mode_ = FailsafeMode::follow_person;
    }
    returned_reason_ = t->reason;
  }
  msg::Reference r;
  bool from_admittance = true;
  if (this_step) {
    r = *this_step;
  } else if (newest) {
    // Admittance lost: from the last reference, the admittance's model driven by the person's
    // horizontal force (it comes to rest when nobody pushes); the height holds.
    if (!live_.live()) {
      if (!coasting_) {
        coast_.start(*newest);
        coast_start_ = step;
        descent_.reset();
      }
      coasting_ = true;
      from_admittance = false;
      if (landed_) wrench = nullptr;   // nobody guides a vehicle on the ground
      r = coast_.next(step, wrench);
      // Held long enough: descend (GuidedDescent) to slightly below the ground, and land.
      const double descending_s = static_cast<double>(step - coast_start_) * dt_ - hold_s_;
      const auto phase = static_cast<control::MissionPhase>(r.phase);
      if (descending_s > 0.0 && phase != control::MissionPhase::landed) {
        descent_.advance(std::hypot(r.velocity_mps[0], r.velocity_mps[1]));
        const double z = r.position_m[2] - descent_.descended_m();
        if (z <= -kBelowGroundM) {
          r.position_m[2] = -kBelowGroundM;
          r.velocity_mps[2] = r.accel_mps2[2] = 0.0;
          r.phase = static_cast<std::uint8_t>(control::MissionPhase::landed);
          landed_ = true;
        } else {
          r.position_m[2] = z;
          r.velocity_mps[2] -= descent_.speed_mps();
          r.phase = static_cast<std::uint8_t>(control::MissionPhase::landing);
        }
      }
    } else {
      // Missing, not yet lost: coast from the first missing period.
      r = extrapolate(*newest, step, dt_);
    }
  } else {
    return std::nullopt;   // nothing to track yet
  }
  // The admittance is back after a coast: blend its reference in (chain::ReferenceCoast).
  if (from_admittance && coasting_) {
    coasting_ = false;
    coast_.hand_back();
    transitions_.add({step, kReference, mode_, FailsafeMode::handback,
                      returned_reason_.empty() ? "the reference returned" : returned_reason_});
    mode_ = FailsafeMode::handback;
  }
  if (from_admittance) {
    r = coast_.blend(r, step);
    landed_ = false;
    if (mode_ == FailsafeMode::handback && !coast_.handing_back()) {
      transitions_.add({step, kReference, mode_, FailsafeMode::normal, "blend complete"});
      mode_ = FailsafeMode::normal;
    }
  }
  returned_reason_.clear();
  return r;
}

// ---------------------------------------------------------------- admittance's force

AdmittanceFailsafe::AdmittanceFailsafe(const control::Params& params, const control::Scenario& scenario, bool realtime)
    : stage_(params, scenario), sensors_(params), live_(failsafe_liveness(params, realtime)),
      stale_after_(params.control.stale_after_periods(realtime)) {}

void AdmittanceFailsafe::observe(const std::vector<msg::FtRaw>& readings, const msg::PlantState& state) {
  sensed_ = sensors_.step(readings, state);
}

void AdmittanceFailsafe::evaluate(long long step) {
  if (const auto t = live_.evaluate(step)) {
    if (!t->now_live) lost_as_ = sensors_.tared() ? FailsafeMode::read_sensors : FailsafeMode::zero_force;
    const auto [from, to] = t->now_live ? std::pair(lost_as_, FailsafeMode::normal) : std::pair(FailsafeMode::normal, lost_as_);
    transitions_.add({step, kHumanWrench, from, to, t->reason});
  }
}

msg::Reference AdmittanceFailsafe::produce(const msg::HumanWrench* wrench, const msg::PlantState& state, bool realtime_catch_up) {
  msg::HumanWrench w;
  if (wrench) {
    w = *wrench;
  } else {
    w.header.step = state.header.step;
  }
  // The agents fly on their own, or this instance resumes after a restart (the position
  // controller coasted to rest meanwhile, where the vehicle is now): follow the vehicle.
  // So does an instance whose own clock jumped past the loss threshold (a stopped process
  // that resumes: its consumers flew without it meanwhile, and its state is that old).
  const bool own_gap = done_step_ >= 0 && w.header.step - done_step_ > stale_after_;
  if (state.control_mode != 0 || resumed_ || own_gap) stage_.reanchor(state);
  resumed_ = false;
  if (!wrench || !live_.live()) {
    // The bridge's wrench is missing for this step, or lost: the admittance's own estimate
    // from the sensors (with the bridge's tare: the same wrench the bridge computes), else no
    // force. Lockstep takes only the estimate of this very step.
    const bool of_this_step = sensed_ && (realtime_catch_up || sensed_->header.step == w.header.step);
    if (of_this_step && sensed_->tared) {
      w.force_n = sensed_->force_n;
      w.torque_nm = sensed_->torque_nm;
      w.tared = true;
    } else {
      w.force_n = w.torque_nm = {0.0, 0.0, 0.0};
    }
  }
  if (realtime_catch_up && done_step_ >= 0 && !own_gap) {
    // Realtime: a wrench lost on the way (best effort, newest sample only) would lose its
    // period of integration, and the push's displacement (the integral of F / C) with it.
    // Hold this force over the gap.
    for (long long k = done_step_ + 1; k < w.header.step && k <= done_step_ + kMaxCatchUpSteps; ++k) {
      msg::HumanWrench held = w;
      held.header.step = k;
      stage_.step(held);
    }
  }
  done_step_ = w.header.step;
  return stage_.step(w);
}

void AdmittanceFailsafe::resume(msg::Reference last) {
  // The predecessor's filtered force is kept: the position controller followed the person
  // meanwhile with the same model, and a push going on is closer to it than to none. The
  // position and velocity re-anchor to the vehicle at the first step.
  last.admittance_velocity_mps = {0.0, 0.0, 0.0};
  stage_.restore(last);
  resumed_ = true;
}

// ---------------------------------------------------------------- plant's hold-command

// Never latched (flap_latch_s): a UAV flying its frozen last command is no place to stay, and
// the agent that answers again flies it (docs/failsafe.md: "when the agent's commands return").
CommandHold::CommandHold(const control::Params& params, int uav_count, bool realtime)
    : live_(static_cast<std::size_t>(uav_count), failsafe_liveness(params, realtime, Flapping::hand_back)),
      last_(static_cast<std::size_t>(uav_count)) {}

std::vector<msg::RotorCmd> CommandHold::apply(long long step, const std::vector<const msg::RotorCmd*>& this_step,
                                              const std::vector<const msg::RotorCmd*>& newest) {
  const std::size_t n = live_.size();
  std::vector<msg::RotorCmd> cmds(n);
  applied_mode_ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (this_step[i]) {
      last_[i] = *this_step[i];
    } else {
      ++missing_;
      if (newest[i]) last_[i] = *newest[i];   // a late command is better than an older one
    }
    if (last_[i]) live_[i].saw(std::min<long long>(step, last_[i]->header.step));
    if (const auto t = live_[i].evaluate(step)) {
      transitions_.add(hold_command_transition(step, static_cast<int>(i) + 1, *t));
    }
    // A missing rotor command holds that UAV's last command.
    cmds[i] = last_[i].value_or(msg::RotorCmd{});
    cmds[i].uav_id = static_cast<std::uint8_t>(i + 1);
    applied_mode_ = std::max(applied_mode_, cmds[i].mode);
  }
  return cmds;
}

}  // namespace tandem::chain
