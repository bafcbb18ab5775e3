// Force-torque sensing at the UAV attachment points and the human-wrench estimate.
//
// Model (docs/sensors.md): the payload (mass m_p) is pushed by the human with F_h (world) and
// held by the N UAVs through N sensors. Its translational dynamics give
//   sum_i F_i = m_p (a + g e_z) - F_h,
// where F_i is the force UAV i exerts on the payload. Each sensor carries an equal share
// F_i = (m_p (a + g e_z) - F_h) / N, expressed in the sensor frame (body frame rotated by the
// sensor's mounting yaw), plus its bias and noise. The torque reading is the moment of the
// sensor's share about the payload CoM seen at the sensor: tau_i = -rho_i x (R^T F_i) in the
// sensor frame, plus bias and noise.
#pragma once

#include <span>
#include <vector>

#include "tandem/control/params.hpp"

namespace tandem::control {

struct FtReading {
  Vec3 force_n = Vec3::Zero();
  Vec3 torque_nm = Vec3::Zero();
};

/// Rotation body -> world for Euler angles (phi, theta, psi), R = Rz(psi) Ry(theta) Rx(phi).
Eigen::Matrix3d rotation_body_to_world(const Vec3& attitude_rad);

class ForceSensorModel {
 public:
  ForceSensorModel(const VehicleParams& vehicle, const SensorParams& sensors);
  /// Noise-free-plus-bias readings of every sensor, plus the given noise samples
  /// (force_noise[i], torque_noise[i], already scaled; an empty list means no noise), into
  /// `out` (one entry per sensor).
  void readings(const Vec3& attitude_rad, const Vec3& accel_mps2, const Vec3& human_force_n,
                std::span<const Vec3> force_noise, std::span<const Vec3> torque_noise,
                std::span<FtReading> out) const;
  /// The same, returned.
  std::vector<FtReading> readings(const Vec3& attitude_rad, const Vec3& accel_mps2,
                                  const Vec3& human_force_n, const std::vector<Vec3>& force_noise,
                                  const std::vector<Vec3>& torque_noise) const;
  /// The bias-free, noise-free wrench each sensor carries in this model, body frame: an equal
  /// share of what the payload's translational dynamics need, and its moment -(rho_i x f_i).
  void carried(const Vec3& attitude_rad, const Vec3& accel_mps2, const Vec3& human_force_n, std::span<Vec3> force_body_n,
               std::span<Vec3> torque_body_nm) const;
  /// Sensor i's reading of a wrench it carries, given in the body frame (the force UAV i exerts
  /// on the payload, and the moment), rotated into the sensor frame, with its bias and the given
  /// noise (nullptr: none). The built-in readings above and a physics engine's joint wrenches
  /// (world::DartWorld) both end here: one bias and noise model.
  FtReading measured(std::size_t i, const Vec3& force_body_n, const Vec3& torque_body_nm, const Vec3* force_noise,
                     const Vec3* torque_noise) const;

 private:
  VehicleParams vehicle_;
  SensorParams sensors_;
};

struct WrenchEstimatorState {
  int tare_samples = 0;
  std::vector<Vec3> force_offset_sum;   // per sensor, accumulated during taring
  std::vector<Vec3> torque_offset_sum;
  std::vector<Vec3> force_bias;         // per sensor, valid once tared
  std::vector<Vec3> torque_bias;
  bool tared = false;
  Vec3 filtered_force_n = Vec3::Zero();
  Vec3 filtered_torque_nm = Vec3::Zero();
  bool filter_initialised = false;
};

struct WrenchEstimate {
  Vec3 force_n = Vec3::Zero();     // world frame
  Vec3 torque_nm = Vec3::Zero();   // world frame
  bool tared = false;
};

/// The bridge's estimator: tares each sensor at start (the expected reading without a human
/// force is subtracted, so the bias is what remains), compensates the payload's gravity and
/// inertia from the measured attitude and acceleration, combines the sensors, optionally
/// low-passes, and returns the world-frame human wrench. Uses the controller's model.
class WrenchEstimator {
 public:
  WrenchEstimator(const VehicleParams& model, const SensorParams& sensor_geometry,
                  const BridgeParams& params, double dt_s);
  WrenchEstimatorState initial_state() const;
  WrenchEstimate update(WrenchEstimatorState& state, std::span<const FtReading> readings,
                        const Vec3& attitude_rad, const Vec3& accel_mps2) const;

 private:
  VehicleParams model_;
  SensorParams geometry_;   // only mounting_yaw_rad is used: the bridge knows how sensors sit
  BridgeParams params_;
  double dt_;
  int tare_sample_count_;
};

}  // namespace tandem::control
