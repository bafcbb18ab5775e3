#include "parameter_error.hpp"
#include "tandem/control/position_controller.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

using detail::kAxis;

[[noreturn]] void reject(const std::string& name, double value, const char* expected) {
  detail::reject_parameter("PositionController", name, value, expected);
}

void validate(const PositionControlParams& p, const VehicleParams& model, double dt_s) {
  for (int i = 0; i < 3; ++i) {
    const std::string axis = kAxis[i];
    if (!(p.kp[i] > 0.0) || !std::isfinite(p.kp[i])) reject("kp." + axis, p.kp[i], "> 0");
    if (!(p.kv_initial[i] >= 0.0) || !std::isfinite(p.kv_initial[i]))
      reject("kv_initial." + axis, p.kv_initial[i], ">= 0");
    if (!(p.beta[i] >= 0.0) || !std::isfinite(p.beta[i])) reject("beta." + axis, p.beta[i], ">= 0");
    if (p.kv_max && !((*p.kv_max)[i] >= p.kv_initial[i]))
      reject("kv_max." + axis, (*p.kv_max)[i], ">= kv_initial");
  }
  if (p.ep_sign != -1.0 && p.ep_sign != 1.0) reject("ep_sign", p.ep_sign, "-1 or +1");
  if (!(p.min_vertical_accel_g > 0.0 && p.min_vertical_accel_g <= 1.0))
    reject("min_vertical_accel_g", p.min_vertical_accel_g, "in (0, 1]");
  if (!(p.compensation_natural_freq_radps > 0.0) || !std::isfinite(p.compensation_natural_freq_radps))
    reject("compensation_natural_freq_radps", p.compensation_natural_freq_radps, "> 0 and finite");
  if (!(p.max_tilt_rad > 0.0 && p.max_tilt_rad < kPi / 2.0))
    reject("max_tilt_rad", p.max_tilt_rad, "in (0, pi/2)");
  if (!std::isfinite(p.yaw_des_rad)) reject("yaw_des_rad", p.yaw_des_rad, "finite");
  const double mass = model.total_mass_kg();
  if (!(mass > 0.0) || !std::isfinite(mass)) reject("model total mass (kg)", mass, "> 0");
  if (!(model.gravity_mps2 > 0.0)) reject("model gravity_mps2", model.gravity_mps2, "> 0");
  if (!(model.linear_drag_nspm >= 0.0))
    reject("model linear_drag_nspm", model.linear_drag_nspm, ">= 0");
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) reject("dt_s", dt_s, "> 0 and finite");
}

}  // namespace

PositionController::PositionController(const PositionControlParams& params,
                                       const VehicleParams& model, double dt_s, const ThrustRange& thrust)
    : params_(params),
      mass_kg_(model.total_mass_kg()),
      gravity_(model.gravity_mps2),
      linear_drag_(model.linear_drag_nspm),
      dt_(dt_s),
      thrust_(thrust) {
  validate(params_, model, dt_);
  if (!(thrust.min_n >= 0.0) || !(thrust.max_n > thrust.min_n)) reject("thrust range max (N)", thrust.max_n, "> min >= 0");
}

PositionControllerState PositionController::initial_state() const {
  PositionControllerState state;
  state.kv_hat = params_.kv_initial;   // E3
  return state;
}

PositionControlOutput PositionController::compute(const PositionReference& ref,
                                                  const Vec3& position_m, const Vec3& velocity_mps,
                                                  const PositionControllerState& state) const {
  PositionControlOutput out;
  // The compensated errors (zero compensation: the paper's errors).
  const Vec3 e_p = ref.position_m - position_m - state.compensation_position_m;              // eq. pos_error
  const Vec3 ed_p = ref.velocity_mps - velocity_mps - state.compensation_velocity_mps;       // eq. pos_error_dot
  const Vec3 e_v = params_.kp.cwiseProduct(e_p) + ed_p;                                     // eq. vel_error
  const Vec3 q_p = -linear_drag_ * velocity_mps / mass_kg_;                  // drag of eq. state_space_equ

  // eq. designed_virtual_cont_equ; E2: the printed -E_p by default (ep_sign = -1).
  Vec3 u_v = state.kv_hat.cwiseProduct(e_v) + params_.ep_sign * e_p + params_.kp.cwiseProduct(ed_p) +
             ref.accel_mps2 - q_p;

  // E5: keep the thrust pointing up so the arctangents below cannot flip sign.
  const double min_lift = params_.min_vertical_accel_g * gravity_;
  if (u_v.z() + gravity_ < min_lift) {
    u_v.z() = min_lift - gravity_;
    out.saturated = true;
  }

  // eq. equ_des_orient with E1 (u_vz + g under the root).
  const double lift = u_v.z() + gravity_;
  const double psi_d = params_.yaw_des_rad;
  const double c_psi = std::cos(psi_d);
  const double s_psi = std::sin(psi_d);
  out.thrust_n = mass_kg_ * std::sqrt(u_v.x() * u_v.x() + u_v.y() * u_v.y() + lift * lift);
  // Only what the rotors can give (the allocator would cap it anyway): no setpoint beyond
  // physics, and the adaptation sees the saturation.
  if (out.thrust_n > thrust_.max_n || out.thrust_n < thrust_.min_n) {
    out.thrust_n = std::clamp(out.thrust_n, thrust_.min_n, thrust_.max_n);
    out.saturated = true;
  }
  // Robust law: the tilt of the thrust vector (u_x, u_y, lift), not each angle, within
  // max_tilt, by scaling the horizontal demand (its direction kept). Per axis, 20 deg of roll
  // and of pitch make 27.9 deg of tilt, past the agents' 25 deg watchdog.
  double u_x = u_v.x(), u_y = u_v.y();
  if (params_.adaptation_law == AdaptationLaw::robust) {
    const double horizontal = std::hypot(u_x, u_y);
    const double allowed = lift * std::tan(params_.max_tilt_rad);
    if (horizontal > allowed) {
      u_x *= allowed / horizontal;
      u_y *= allowed / horizontal;
      out.saturated = true;
      out.thrust_n = std::clamp(mass_kg_ * std::hypot(allowed, lift), thrust_.min_n, thrust_.max_n);
    }
  }
  double theta_d = std::atan((u_x * c_psi + u_y * s_psi) / lift);
  // phi_d uses the unclamped theta_d: together they invert the thrust direction exactly.
  double phi_d = std::atan(std::cos(theta_d) * (u_x * s_psi - u_y * c_psi) / lift);
  if (std::abs(theta_d) > params_.max_tilt_rad || std::abs(phi_d) > params_.max_tilt_rad) {
    out.saturated = true;
    theta_d = std::clamp(theta_d, -params_.max_tilt_rad, params_.max_tilt_rad);   // E5
    phi_d = std::clamp(phi_d, -params_.max_tilt_rad, params_.max_tilt_rad);
    // The thrust of the clamped tilt with the asked vertical acceleration: m lift /
    // (cos phi cos theta) equals the root above for the unclamped angles, and keeps the
    // horizontal demand that the clamp refused from lifting the vehicle (the thrust magnitude
    // of the unclamped demand, tilted only by the clamp, climbed at the thrust cap).
    if (params_.adaptation_law == AdaptationLaw::robust) {
      out.thrust_n = std::clamp(mass_kg_ * lift / (std::cos(phi_d) * std::cos(theta_d)), thrust_.min_n, thrust_.max_n);
    }
  }

  out.attitude_des_rad = Vec3(phi_d, theta_d, psi_d);
  out.position_error_m = e_p;
  out.velocity_error_mps = e_v;
  out.virtual_control_mps2 = u_v;
  return out;
}

Vec3 PositionController::accel_for_attitude(const Vec3& attitude_rad, const Vec3& velocity_mps,
                                            double vertical_accel_mps2) const {
  const Vec3 q_p = -linear_drag_ * velocity_mps / mass_kg_;
  // At zero error u_v = R_d'' - q_p (eq. designed_virtual_cont_equ); the E5 guard as in compute().
  double u_z = vertical_accel_mps2 - q_p.z();
  const double min_lift = params_.min_vertical_accel_g * gravity_;
  if (u_z + gravity_ < min_lift) u_z = min_lift - gravity_;
  const double theta = std::clamp(attitude_rad.y(), -params_.max_tilt_rad, params_.max_tilt_rad);
  const double phi = std::clamp(attitude_rad.x(), -params_.max_tilt_rad, params_.max_tilt_rad);
  return virtual_control_of(Vec3(phi, theta, 0.0), u_z) + q_p;
}

Vec3 PositionController::virtual_control_of(const Vec3& attitude_rad, double u_z) const {
  // equ_des_orient solved for u_x, u_y: with c = cos psi_d, s = sin psi_d,
  //   u_x c + u_y s = lift tan theta,  u_x s - u_y c = lift tan phi / cos theta,
  // and [c s; s -c] is its own inverse.
  const double lift = u_z + gravity_;
  const double theta = attitude_rad.y();
  const double phi = attitude_rad.x();
  const double along = lift * std::tan(theta);
  const double across = lift * std::tan(phi) / std::cos(theta);
  const double c_psi = std::cos(params_.yaw_des_rad);
  const double s_psi = std::sin(params_.yaw_des_rad);
  return Vec3(c_psi * along + s_psi * across, s_psi * along - c_psi * across, u_z);
}

void PositionController::compensate(PositionControllerState& state, const Vec3& unachieved_mps2) const {
  // The compensation decays as a critically damped system of its own natural frequency, below
  // the large-signal bandwidth of the rate-limited tilt (about max_rate / max_tilt = 2.9 rad/s):
  // the law answers what the limits did not deliver only that slowly, so it cannot ring against
  // them (with Farrell's choice, the loop's own gains, a perturbed roll loop kept a +-20 deg
  // limit cycle at 0.5 Hz).
  const double w = params_.compensation_natural_freq_radps;
  const Vec3 k1 = Vec3::Constant(w * w);
  const Vec3 k2 = Vec3::Constant(2.0 * w);
  // Semi-implicit Euler: velocity first, then position with the new velocity.
  state.compensation_velocity_mps +=
      dt_ * (-k1.cwiseProduct(state.compensation_position_m) - k2.cwiseProduct(state.compensation_velocity_mps) - unachieved_mps2);
  state.compensation_position_m += dt_ * state.compensation_velocity_mps;
}

void PositionController::adapt(PositionControllerState& state, const PositionControlOutput& out,
                               bool limited) const {
  if (!params_.adaptation_enabled) return;
  // Robust law: anti-windup. A saturated output is not the law's: integrating its error would
  // wind K_v hat up against a disturbance the vehicle cannot answer faster.
  if (params_.adaptation_law == AdaptationLaw::robust && (out.saturated || limited)) return;
  // eq. adaptation_law, explicit Euler over one period.
  state.kv_hat += dt_ * params_.beta.cwiseProduct(out.velocity_error_mps.cwiseAbs2());
  // E3: the law only grows K_v hat; the projection bound caps it (projection onto
  // [K_v hat(0), kv_max]: the lower end holds by itself, the law never decreases).
  if (params_.kv_max) state.kv_hat = state.kv_hat.cwiseMin(*params_.kv_max);
}

}  // namespace tandem::control
