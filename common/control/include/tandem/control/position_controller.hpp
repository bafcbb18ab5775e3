// Adaptive backstepping position controller (eq. pos_error ... equ_des_orient) with the
// errata E1, E2, E3 and E5.
#pragma once

#include <limits>

#include "tandem/control/params.hpp"

namespace tandem::control {

struct PositionReference {
  Vec3 position_m = Vec3::Zero();   // X_d
  Vec3 velocity_mps = Vec3::Zero();
  Vec3 accel_mps2 = Vec3::Zero();
};

struct PositionControllerState {
  Vec3 kv_hat = Vec3(2.0, 2.0, 2.0);   // diagonal of K_v hat
  /// Command-filter compensation (Farrell, Polycarpou, Sharma, Dong 2009, "Command filtered
  /// backstepping"): the part of the position and velocity error that the limits (tilt clamp,
  /// limited command filter) caused. The law acts on the error minus this, so it does not answer
  /// its own unachieved command with more tilt (with a rate-limited tilt that is a relay with
  /// delay: a limit cycle). Zero while no limit binds.
  Vec3 compensation_position_m = Vec3::Zero();
  Vec3 compensation_velocity_mps = Vec3::Zero();
};

struct PositionControlOutput {
  double thrust_n = 0.0;               // U_th (E1)
  Vec3 attitude_des_rad = Vec3::Zero();  // (phi_d, theta_d, psi_d), clamped (E5)
  Vec3 position_error_m = Vec3::Zero();  // E_p
  Vec3 velocity_error_mps = Vec3::Zero();  // E_v
  Vec3 virtual_control_mps2 = Vec3::Zero();  // U_v after the E5 guard
  /// A limit bound this step (tilt clamp, thrust range, E5 guard): the vehicle is asked for
  /// less than the law wants, so the robust adaptation does not integrate it.
  bool saturated = false;
};

/// The total thrust the allocation can deliver (Allocator::min_thrust_n / max_thrust_n).
struct ThrustRange {
  double min_n = 0.0;
  double max_n = std::numeric_limits<double>::infinity();
};

class PositionController {
 public:
  PositionController(const PositionControlParams& params, const VehicleParams& model, double dt_s,
                     const ThrustRange& thrust = {});

  PositionControllerState initial_state() const;
  /// eq. designed_virtual_cont_equ and equ_des_orient for the given reference and state.
  PositionControlOutput compute(const PositionReference& ref, const Vec3& position_m,
                                const Vec3& velocity_mps, const PositionControllerState& state) const;
  /// The inverse of equ_des_orient: the reference acceleration for which compute(), with zero
  /// position and velocity error, asks for exactly the given roll and pitch (yaw: psi_d) at this
  /// velocity and vertical acceleration. A controller taking over a flying vehicle starts its
  /// reference with it, so that its first attitude command is the attitude the vehicle has:
  /// the measured acceleration would include external forces (a person's push) that the
  /// controller would answer with a tilt step.
  Vec3 accel_for_attitude(const Vec3& attitude_rad, const Vec3& velocity_mps, double vertical_accel_mps2) const;
  /// U_v (x, y) that asks for `attitude_rad` (roll, pitch) at the vertical virtual control
  /// `u_z` (the inverse of equ_des_orient; z is u_z).
  Vec3 virtual_control_of(const Vec3& attitude_rad, double u_z) const;
  /// Advances the compensation one period: xi'' = -K1 xi - K2 xi' - delta, with the loop's own
  /// gains (K1 = k_v k_p + ep_sign, K2 = k_v + k_p) and delta = achieved - asked U_v.
  void compensate(PositionControllerState& state, const Vec3& unachieved_mps2) const;
  /// eq. adaptation_law, one period (explicit Euler), with the optional projection bound; the
  /// robust law (the default) skips a saturated output (`out.saturated` or `limited`: the
  /// attitude command filter held the command back).
  void adapt(PositionControllerState& state, const PositionControlOutput& out, bool limited = false) const;

 private:
  PositionControlParams params_;
  double mass_kg_;
  double gravity_;
  double linear_drag_;
  double dt_;
  ThrustRange thrust_;
};

}  // namespace tandem::control
