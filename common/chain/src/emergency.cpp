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
}  // namespace

EmergencyController::EmergencyController(const control::Params& params, int uav_id)
    : params_(params), uav_id_(uav_id), dt_(params.control.dt_s()), position_(params), attitude_(params),
      allocator_(params) {}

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
  // After the hold, descend at the bounded speed to slightly below the ground.
  const double target_z = ground_z_ - kBelowGroundM;
  control::MissionPhase phase = control::MissionPhase::interactive;
  if (t > fs.emergency_hold_s) {
    const double z = p.z() - fs.emergency_descent_speed_mps * (t - fs.emergency_hold_s);
    if (z <= target_z) {
      p.z() = target_z;
      v.z() = a.z() = 0.0;
      phase = control::MissionPhase::landed;
    } else {
      p.z() = z;
      v.z() -= fs.emergency_descent_speed_mps;
      phase = control::MissionPhase::landing;
    }
  }
  r.phase = static_cast<std::uint8_t>(phase);
  r.position_m = to_array(p);
  r.velocity_mps = to_array(v);
  r.accel_mps2 = to_array(a);
  r.hold_point_m = to_array(hold_m_);
  return r;
}

msg::Allocation EmergencyController::step(const msg::PlantState& state) {
  const msg::Reference r = reference(state.header.step);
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
