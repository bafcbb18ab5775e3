// Per-quadrotor mixer: (F_qi, tau_qi) <-> rotor speeds w_ij (eq. total_i_thrust_moments).
// Plus configuration, rotor 1 on +x, 2 on +y, 3 on -x, 4 on -y; rotors 1 and 3 give +z torque.
#pragma once

#include <array>

#include "tandem/control/params.hpp"

namespace tandem::control {

struct RotorSpeeds {
  Vec4 speed_radps = Vec4::Zero();
  std::array<bool, 4> saturated{};   // true where the unclamped speed was outside the limits
};

class Mixer {
 public:
  Mixer(double arm_length_m, const RotorParams& rotor);

  /// Rotor thrusts f_ij (N) that produce (F, tau) exactly: the inverse of
  /// eq. total_i_thrust_moments. May be negative or above the limits.
  Vec4 rotor_thrusts(double thrust_n, const Vec3& moment_nm) const;
  /// Rotor speeds w = sqrt(f / k_f), clamped to [speed_min, speed_max]; negative thrust -> min.
  RotorSpeeds rotor_speeds(double thrust_n, const Vec3& moment_nm) const;
  /// eq. total_i_thrust_moments: (F_qi, tau_qi) produced by the given rotor speeds.
  Vec4 wrench_from_speeds(const Vec4& speed_radps) const;   // [F, tau_x, tau_y, tau_z]
  /// The 4x4 matrix A with [F, tau]^T = A f (rotor thrusts f).
  const Eigen::Matrix4d& thrust_to_wrench() const { return thrust_to_wrench_; }
  const RotorParams& rotor() const { return rotor_; }

 private:
  RotorParams rotor_;
  Eigen::Matrix4d thrust_to_wrench_;
  Eigen::Matrix4d wrench_to_thrust_;
};

}  // namespace tandem::control
