// Plant dynamics: the paper's 12-state model (eq. state_space_equ, plus the human force on the
// payload) or the full rigid-body model (R = Rz Ry Rx, body rates with Euler kinematics);
// RK4 with sub-steps; rotor model via the mixer and Lambda; ground contact.
#pragma once

#include <span>
#include <vector>

#include "tandem/control/mixer.hpp"
#include "tandem/control/params.hpp"

namespace tandem::control {

struct RigidBodyState {
  Vec3 position_m = Vec3::Zero();
  Vec3 velocity_mps = Vec3::Zero();
  Vec3 attitude_rad = Vec3::Zero();      // phi, theta, psi
  /// Paper model: the Euler rates (phi', theta', psi') (small-angle assumption p,q,r = Euler
  /// rates). Rigid-body model: the body rates (p, q, r).
  Vec3 angular_rate_radps = Vec3::Zero();
  bool on_ground = true;
};

struct PlantInput {
  double thrust_n = 0.0;                 // U_th
  Vec3 moment_nm = Vec3::Zero();         // U_m
  Vec3 human_force_n = Vec3::Zero();     // world frame, on the payload
};

struct StateDerivative {
  Vec3 velocity_mps = Vec3::Zero();
  Vec3 accel_mps2 = Vec3::Zero();
  Vec3 attitude_rate_radps = Vec3::Zero();
  Vec3 angular_accel_radps2 = Vec3::Zero();
};

class PlantDynamics {
 public:
  PlantDynamics(const VehicleParams& vehicle, PlantModel model);

  /// Total wrench [U_th, U_m] of all rotors (eq. total_i_thrust_moments and contro_input):
  /// speeds holds one Vec4 per UAV.
  Vec4 wrench_from_rotor_speeds(std::span<const Vec4> speeds) const;
  /// One UAV's own wrench [F_qi, tau_qi] from its rotor speeds (eq. total_i_thrust_moments):
  /// the term wrench_from_rotor_speeds() sums for it.
  Vec4 uav_wrench_from_rotor_speeds(const Vec4& speeds) const { return mixer_.wrench_from_speeds(speeds); }
  /// Time derivative of the state (no ground contact).
  StateDerivative derivative(const RigidBodyState& state, const PlantInput& input) const;
  /// Advance by dt with `substeps` RK4 steps, input held constant; then ground contact:
  /// the system cannot go below z = 0; while on the ground with thrust not exceeding weight it
  /// rests level (velocity, attitude and rates zeroed).
  void step(RigidBodyState& state, const PlantInput& input, double dt_s, int substeps) const;
  /// Euler rates (phi', theta', psi') of the state.
  Vec3 euler_rates(const RigidBodyState& state) const;
  /// Body rates (p, q, r) of the state.
  Vec3 body_rates(const RigidBodyState& state) const;

  const VehicleParams& vehicle() const { return vehicle_; }
  PlantModel model() const { return model_; }

 private:
  VehicleParams vehicle_;
  PlantModel model_;
  Mixer mixer_;
  double mass_;
  Vec3 inertia_;
};

}  // namespace tandem::control
