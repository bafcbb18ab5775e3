#include "parameter_error.hpp"
#include "tandem/control/attitude_controller.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

using detail::kAxis;

[[noreturn]] void reject(const std::string& name, double value, const char* expected) {
  detail::reject_parameter("AttitudeController", name, value, expected);
}

double sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

void validate(const AttitudeControlParams& p, const Vec3& inertia, double angular_drag) {
  for (int i = 0; i < 3; ++i) {
    if (!(p.zeta[i] > 0.0) || !std::isfinite(p.zeta[i]))
      reject(std::string("zeta.") + kAxis[i], p.zeta[i], "> 0");
    if (!(inertia[i] > 0.0) || !std::isfinite(inertia[i]))
      reject(std::string("model inertia_kgm2.") + kAxis[i], inertia[i], "> 0");
  }
  if (!(p.epsilon >= 1.0) || !std::isfinite(p.epsilon)) reject("epsilon", p.epsilon, ">= 1");
  if (!(p.gamma > 0.0) || !std::isfinite(p.gamma)) reject("gamma", p.gamma, "> 0");
  if (!(p.kappa1 > 0.0) || !std::isfinite(p.kappa1)) reject("kappa1", p.kappa1, "> 0");
  if (!(p.kappa2 > 0.0) || !std::isfinite(p.kappa2)) reject("kappa2", p.kappa2, "> 0");
  if (!(p.boundary_layer_radps >= 0.0) || !std::isfinite(p.boundary_layer_radps))
    reject("boundary_layer_radps", p.boundary_layer_radps, ">= 0");
  if (!(angular_drag >= 0.0) || !std::isfinite(angular_drag))
    reject("model angular_drag_nmsprad", angular_drag, ">= 0");
}

}  // namespace

AttitudeController::AttitudeController(const AttitudeControlParams& params,
                                       const VehicleParams& model)
    : params_(params),
      inertia_(model.total_inertia_kgm2()),
      angular_drag_(model.angular_drag_nmsprad) {
  validate(params_, inertia_, angular_drag_);
}

AttitudeControlOutput AttitudeController::compute(const FilteredCommand& command,
                                                  const Vec3& attitude_rad,
                                                  const Vec3& euler_rate_radps,
                                                  const Vec3& moment_limit_nm) const {
  const AttitudeControlParams& p = params_;
  const Vec3& w = euler_rate_radps;
  const Vec3 e = command.value - attitude_rad;          // eq. att_error
  const Vec3 ed = command.rate - euler_rate_radps;      // eq. att_error_dot

  // Q_Phi of eq. orient_cont_equ: drag and gyroscopic coupling of eq. state_space_equ.
  const Vec3 q_phi(
      (-angular_drag_ * w.x() + (inertia_.y() - inertia_.z()) * w.y() * w.z()) / inertia_.x(),
      (-angular_drag_ * w.y() + (inertia_.z() - inertia_.x()) * w.x() * w.z()) / inertia_.y(),
      (-angular_drag_ * w.z() + (inertia_.x() - inertia_.y()) * w.x() * w.y()) / inertia_.z());

  AttitudeControlOutput out;
  out.attitude_error_rad = e;
  for (int i = 0; i < 3; ++i) {
    const double abs_e = std::abs(e[i]);
    // eq. sliding_surface: sgn(E)^eps = |E|^eps sgn(E).
    const double s = ed[i] + p.zeta[i] * e[i] + p.gamma * std::pow(abs_e, p.epsilon) * sign(e[i]);
    // d/dt (|E|^eps sgn E) = eps |E|^(eps-1) E' (eq. sliding_surface_dot); for eps = 1 the
    // factor is 1 everywhere (pow(0, 0) = 1), which is the right limit.
    const double slope = p.zeta[i] + p.gamma * p.epsilon * std::pow(abs_e, p.epsilon - 1.0);
    // E12: boundary layer sat(S / Phi_b); Phi_b = 0 is the paper's sgn(S) (eq. control_final).
    const double reaching = p.boundary_layer_radps > 0.0
                                ? std::clamp(s / p.boundary_layer_radps, -1.0, 1.0)
                                : sign(s);
    // eq. orient_cont_equ (u_hat plus the reaching law of eq. control_final, b = 1 / I).
    out.moment_nm[i] = inertia_[i] * (command.accel[i] - q_phi[i] + slope * ed[i] +
                                      p.kappa1 * s + p.kappa2 * reaching);
    out.sliding_surface[i] = s;
    if (p.saturation_aware && std::abs(out.moment_nm[i]) > moment_limit_nm[i]) {
      out.moment_nm[i] = std::clamp(out.moment_nm[i], -moment_limit_nm[i], moment_limit_nm[i]);
      out.saturated = true;
    }
  }
  return out;
}

}  // namespace tandem::control
