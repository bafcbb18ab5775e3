#include "tandem/chain/emergency.hpp"

#include <algorithm>
#include <cmath>

namespace tandem::chain {

namespace {
// The descent ends this far below the ground so that the system really touches down (as the
// mission landing does, docs/control.md).
constexpr double kBelowGroundM = 0.05;
// Without virtual damping (C = 0) the admittance gives no stopping time; use a typical one.
constexpr double kDefaultStopTimeConstantS = 0.6;
// Realtime: a gap in the states longer than this is not caught up step by step.
constexpr long long kMaxCatchUpSteps = 100;
}  // namespace

EmergencyController::EmergencyController(const control::Params& params, int uav_id)
    : params_(params), uav_id_(uav_id), dt_(params.control.dt_s()), position_(params), attitude_(params),
      allocator_(params), follow_(failsafe_admittance(params), params.control.dt_s()),
      descent_(params.control.failsafe.emergency_descent_speed_mps, params.control.dt_s()) {}

void EmergencyController::engage(const msg::PlantState& state) {
  engaged_step_ = state.header.step;
  start_m_ = to_vec3(state.position_m);
  start_mps_ = to_vec3(state.velocity_mps);
  start_mps2_ = to_vec3(state.accel_mps2);
  // The measured acceleration includes what a person pushing does; the vehicle's own attitude
  // gives the part the rotors make. Their difference is the push's: the reference's
  // acceleration feedforward starts with it (so the first attitude command is the attitude the
  // vehicle has) and lets it fade with the stop time constant, so that the local controller
  // takes the push over gradually instead of answering it at once with a tilt step (3 rad/s of
  // pitch rate measured, engaging during a 4 N push).
  push_mps2_ = position_.accel_for_attitude(state) - start_mps2_;
  // A reference that stopped dead while the system moves would ask for a tilt step the rotors
  // cannot follow. Instead the reference starts with the measured position, velocity and
  // acceleration and comes to rest as a critically damped system with the admittance's time
  // constant M / C per axis: v(t) = (v0 + b t) e^{-t/tau}, b = a0 + v0 / tau — continuous in
  // acceleration, so the commanded tilt does not jump.
  const auto& adm = params_.control.admittance;
  for (int a = 0; a < 3; ++a) {
    const double c = adm.virtual_damping_nspm(a);
    stop_time_constant_s_(a) = std::min(c > 0.0 ? adm.virtual_mass_kg(a) / c : kDefaultStopTimeConstantS,
                                        params_.control.failsafe.stop_time_constant_s);
  }
  for (int a = 0; a < 3; ++a) {
    const double tau = stop_time_constant_s_(a);
    const double b = start_mps2_(a) + start_mps_(a) / tau;
    hold_m_(a) = start_m_(a) + start_mps_(a) * tau + b * tau * tau;
  }
  // Horizontally the admittance takes over where the vehicle is: its filtered force starts at
  // the one that gives the measured acceleration (M a0 + C v0), so the reference's
  // acceleration does not jump, and relaxes to the person's force with the admittance's own
  // low-pass (no force: to rest, as above).
  const control::AdmittanceParams& follow = failsafe_admittance(params_);
  follow_state_ = control::Admittance::at_rest(start_m_);
  follow_state_.velocity_mps = start_mps_;
  for (int a = 0; a < 2; ++a) {
    follow_state_.filtered_force_n(a) = follow.virtual_mass_kg(a) * start_mps2_(a) + follow.virtual_damping_nspm(a) * start_mps_(a);
  }
  follow_step_ = state.header.step;
  descent_.reset();
  // The lost controller's state is not available here: start the adaptation from K_v(0) and
  // the command filter at the measured attitude, so the first command does not jump.
  control::PositionControllerState controller;
  controller.kv_hat = params_.control.position.kv_initial;
  control::CommandFilterState filter;
  filter.value = to_vec3(state.attitude_rad);
  filter.rate = to_vec3(state.euler_rate_radps);
  position_.restore(controller, filter);
}

msg::Reference EmergencyController::reference(long long step) const {
  msg::Reference r;
  r.header.step = step;
  const auto& fs = params_.control.failsafe;
  const double t = engaged_step_ ? static_cast<double>(step - *engaged_step_) * dt_ : 0.0;
  control::Vec3 p, v, a;
  for (int i = 0; i < 3; ++i) {
    const double tau = stop_time_constant_s_(i);
    const double decay = std::exp(-t / tau);
    const double v0 = start_mps_(i);
    const double b = start_mps2_(i) + v0 / tau;
    p(i) = start_m_(i) + v0 * tau * (1.0 - decay) + b * (tau * tau * (1.0 - decay) - tau * t * decay);
    v(i) = (v0 + b * t) * decay;
    a(i) = (b - (v0 + b * t) / tau) * decay + push_mps2_(i) * decay;
  }
  // After the hold, descend (GuidedDescent, as of the last step()) to slightly below the ground.
  const double target_z = ground_z_ - kBelowGroundM;
  control::MissionPhase phase = control::MissionPhase::interactive;
  if (t > fs.emergency_hold_s) {
    const double z = p.z() - descent_.descended_m();
    if (z <= target_z) {
      p.z() = target_z;
      v.z() = a.z() = 0.0;
      phase = control::MissionPhase::landed;
    } else {
      p.z() = z;
      v.z() -= descent_.speed_mps();
      phase = control::MissionPhase::landing;
    }
  }
  // Horizontally: the admittance following the person (its state as of the last step()).
  const control::Vec3 follow_accel = follow_.acceleration(follow_state_);
  for (int i = 0; i < 2; ++i) {
    const double tau = stop_time_constant_s_(i);
    p(i) = follow_state_.position_m(i);
    v(i) = follow_state_.velocity_mps(i);
    a(i) = follow_accel(i) + push_mps2_(i) * std::exp(-t / tau);
  }
  r.phase = static_cast<std::uint8_t>(phase);
  r.gated_force_n = {0.0, 0.0, 0.0};
  r.position_m = to_array(p);
  r.velocity_mps = to_array(v);
  r.accel_mps2 = to_array(a);
  r.hold_point_m = to_array(hold_m_);
  return r;
}

msg::Allocation EmergencyController::step(const msg::PlantState& state, const msg::HumanWrench* wrench) {
  // The person's horizontal force of this step (the vertical axis holds and descends); none
  // while the bridge still tares or is lost. Over a realtime gap the force is held.
  control::Vec3 force = control::Vec3::Zero();
  if (wrench && wrench->tared) force = control::Vec3(wrench->force_n[0], wrench->force_n[1], 0.0);
  const long long k = state.header.step;
  // Landed: nobody guides a vehicle on the ground. A UAV held (its agent lost): the authority
  // left is for the landing, not for following (docs/failsafe.md, "A lost agent").
  if (reference(k).phase == static_cast<std::uint8_t>(control::MissionPhase::landed) || any_held(state)) force.setZero();
  if (k - follow_step_ > kMaxCatchUpSteps) follow_step_ = k - kMaxCatchUpSteps;
  const double hold_s = params_.control.failsafe.emergency_hold_s;
  while (follow_step_ < k) {
    follow_.advance(follow_state_, force);
    ++follow_step_;
    if (static_cast<double>(follow_step_ - *engaged_step_) * dt_ > hold_s) {
      descent_.advance(std::hypot(follow_state_.velocity_mps(0), follow_state_.velocity_mps(1)));
    }
  }
  const msg::Reference r = reference(k);
  const msg::AttitudeSetpoint sp = position_.step(r, state);
  const msg::WrenchCmd w = attitude_.step(sp, state);
  return allocator_.step(w).at(static_cast<std::size_t>(uav_id_ - 1));
}

msg::Allocation blend(const msg::Allocation& a, const msg::Allocation& b, double alpha) {
  alpha = std::clamp(alpha, 0.0, 1.0);
  msg::Allocation out = b;
  out.thrust_n = (1.0 - alpha) * a.thrust_n + alpha * b.thrust_n;
  for (int i = 0; i < 3; ++i) out.moment_nm[i] = (1.0 - alpha) * a.moment_nm[i] + alpha * b.moment_nm[i];
  return out;
}

}  // namespace tandem::chain
