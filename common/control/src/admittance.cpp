#include "parameter_error.hpp"
#include "tandem/control/admittance.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

namespace tandem::control {
namespace {

using detail::kAxis;

[[noreturn]] void reject(const std::string& name, double value, const char* expected) {
  detail::reject_parameter("Admittance", name, value, expected);
}

// Negated comparisons so that NaN is rejected too.
void require_positive(const std::string& name, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) reject(name, value, "> 0 and finite");
}

void require_non_negative(const std::string& name, double value) {
  if (!(value >= 0.0) || !std::isfinite(value)) reject(name, value, ">= 0 and finite");
}

void validate(const AdmittanceParams& p, double dt_s) {
  for (int i = 0; i < 3; ++i) {
    require_positive(std::string("virtual_mass_kg.") + kAxis[i], p.virtual_mass_kg[i]);
    require_non_negative(std::string("virtual_damping_nspm.") + kAxis[i],
                         p.virtual_damping_nspm[i]);
    require_non_negative(std::string("virtual_stiffness_npm.") + kAxis[i],
                         p.virtual_stiffness_npm[i]);
  }
  require_non_negative("force_threshold_n", p.force_threshold_n);
  require_non_negative("force_lowpass_time_constant_s", p.force_lowpass_time_constant_s);
  require_positive("dt_s", dt_s);
}

}  // namespace

Admittance::Admittance(const AdmittanceParams& params, double dt_s) : params_(params), dt_(dt_s) {
  validate(params_, dt_);
  const double tau = params_.force_lowpass_time_constant_s;
  for (int i = 0; i < 3; ++i) {
    const double m = params_.virtual_mass_kg[i];
    const double c = params_.virtual_damping_nspm[i];
    const double k = params_.virtual_stiffness_npm[i];
    if (tau > 0.0) {
      // eq. equ4 (E14) per axis with e = R_r - R_d: e'' = (f_filt - C e' - K e) / M, and the
      // E16 low-pass f_filt' = (f_gated - f_filt) / tau. State [e, e', f_filt], input f_gated.
      // Zero-order hold: exp([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, 1]].
      Eigen::Matrix4d aug = Eigen::Matrix4d::Zero();
      aug(0, 1) = 1.0;
      aug(1, 0) = -k / m;
      aug(1, 1) = -c / m;
      aug(1, 2) = 1.0 / m;
      aug(2, 2) = -1.0 / tau;
      aug(2, 3) = 1.0 / tau;
      const Eigen::Matrix4d e = (aug * dt_).exp();
      phi_[i] = e.topLeftCorner<3, 3>();
      gamma_[i] = e.topRightCorner<3, 1>();
    } else {
      // No filter (tau = 0): the gated force drives eq. equ4 directly, so the mechanical pair is
      // discretised with f_gated as its input and the third state simply records f_gated.
      Eigen::Matrix3d aug = Eigen::Matrix3d::Zero();
      aug(0, 1) = 1.0;
      aug(1, 0) = -k / m;
      aug(1, 1) = -c / m;
      aug(1, 2) = 1.0 / m;
      const Eigen::Matrix3d e = (aug * dt_).exp();
      phi_[i] = Eigen::Matrix3d::Zero();
      phi_[i].topLeftCorner<2, 2>() = e.topLeftCorner<2, 2>();
      gamma_[i] = Eigen::Vector3d(e(0, 2), e(1, 2), 1.0);
    }
  }
}

AdmittanceState Admittance::at_rest(const Vec3& hold_point_m) {
  AdmittanceState state;
  state.position_m = hold_point_m;
  state.hold_point_m = hold_point_m;
  return state;
}

Vec3 Admittance::gate(const Vec3& force_n) const {
  // E15: a hard gate on the 3-vector norm, not a deadband, so that a force that passes keeps its
  // full impulse (a deadband would change the integral of F).
  return force_n.norm() > params_.force_threshold_n ? force_n : Vec3::Zero();
}

Vec3 Admittance::acceleration(const AdmittanceState& state) const {
  // eq. equ4 (E14) solved for R_r'' with R_d' = R_d'' = 0.
  const Vec3 offset = state.position_m - state.hold_point_m;
  return (state.filtered_force_n - params_.virtual_damping_nspm.cwiseProduct(state.velocity_mps) -
          params_.virtual_stiffness_npm.cwiseProduct(offset))
      .cwiseQuotient(params_.virtual_mass_kg);
}

void Admittance::advance(AdmittanceState& state, const Vec3& measured_force_n) const {
  const Vec3 gated = gate(measured_force_n);
  state.gated_impulse_ns += gated * dt_;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d x(state.position_m[i] - state.hold_point_m[i], state.velocity_mps[i],
                            state.filtered_force_n[i]);
    const Eigen::Vector3d next = phi_[i] * x + gamma_[i] * gated[i];
    state.position_m[i] = state.hold_point_m[i] + next[0];
    state.velocity_mps[i] = next[1];
    state.filtered_force_n[i] = next[2];
  }
}

}  // namespace tandem::control
