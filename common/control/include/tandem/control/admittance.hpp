// Admittance generator: M (R_r'' - R_d'') + C (R_r' - R_d') + K (R_r - R_d) = F_h
// (eq. equ4 as corrected in ERRATA E14; R_d' = R_d'' = 0), per axis, with a hard threshold
// gate (E15) and a unit-gain first-order low-pass of the gated force (E16), discretised
// exactly for a force held constant over each period (zero-order hold).
#pragma once

#include <array>

#include "tandem/control/params.hpp"

namespace tandem::control {

struct AdmittanceState {
  Vec3 position_m = Vec3::Zero();        // R_r
  Vec3 velocity_mps = Vec3::Zero();      // R_r'
  Vec3 filtered_force_n = Vec3::Zero();  // low-pass state
  Vec3 hold_point_m = Vec3::Zero();      // R_d
  Vec3 gated_impulse_ns = Vec3::Zero();  // running integral of the gated force
};

class Admittance {
 public:
  Admittance(const AdmittanceParams& params, double dt_s);

  /// A state at rest at the hold point.
  static AdmittanceState at_rest(const Vec3& hold_point_m);
  /// E15: the force passes unchanged when |F| > threshold, else zero.
  Vec3 gate(const Vec3& force_n) const;
  /// R_r'' of the current state (from eq. equ4 with the filtered force).
  Vec3 acceleration(const AdmittanceState& state) const;
  /// Advance one period with the measured force held constant (gated inside); also
  /// accumulates the gated impulse.
  void advance(AdmittanceState& state, const Vec3& measured_force_n) const;

  double dt_s() const { return dt_; }

 private:
  AdmittanceParams params_;
  double dt_;
  // Per axis: exact discretisation of x = [R_r - R_d, R_r', f_filt] with input f_gated.
  std::array<Eigen::Matrix3d, 3> phi_;
  std::array<Eigen::Vector3d, 3> gamma_;
};

}  // namespace tandem::control
