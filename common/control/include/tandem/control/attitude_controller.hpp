// FNTSMC attitude controller (eq. att_error, sliding_surface, u_hat, control_final,
// orient_cont_equ) with a boundary layer (ERRATA E12).
#pragma once

#include <limits>

#include "tandem/control/command_filter.hpp"
#include "tandem/control/params.hpp"

namespace tandem::control {

struct AttitudeControlOutput {
  Vec3 moment_nm = Vec3::Zero();         // U_m
  Vec3 sliding_surface = Vec3::Zero();   // S_Phi
  Vec3 attitude_error_rad = Vec3::Zero();  // E_Phi
  bool saturated = false;                // a moment was clipped to its limit
};

class AttitudeController {
 public:
  AttitudeController(const AttitudeControlParams& params, const VehicleParams& model);
  /// Stateless: moments for the filtered command and the measured angles and Euler rates. With
  /// params.saturation_aware each moment stays within `moment_limit_nm` (the allocation's
  /// achievable set per axis, Allocator::moment_authority): the sliding-mode law's demand is
  /// clipped axis by axis instead of being scaled jointly by the allocator downstream.
  AttitudeControlOutput compute(const FilteredCommand& command, const Vec3& attitude_rad,
                                const Vec3& euler_rate_radps,
                                const Vec3& moment_limit_nm = Vec3::Constant(std::numeric_limits<double>::infinity())) const;
  const AttitudeControlParams& params() const { return params_; }

 private:
  AttitudeControlParams params_;
  Vec3 inertia_;
  double angular_drag_;
};

}  // namespace tandem::control
