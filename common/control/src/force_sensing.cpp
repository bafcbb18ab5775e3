#include "tandem/control/force_sensing.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

[[noreturn]] void fail(const char* where, const std::string& name, double value,
                       const std::string& expected) {
  std::ostringstream msg;
  msg << where << ": " << name << " = " << value << ", expected " << expected;
  throw std::invalid_argument(msg.str());
}

void require_size(const char* where, const char* name, std::size_t size, int n) {
  if (static_cast<int>(size) != n) {
    fail(where, std::string(name) + ".size()", static_cast<double>(size),
         std::to_string(n) + " (one per quadrotor, attachment_points_m.size())");
  }
}

Eigen::Matrix3d rotation_z(double yaw_rad) {
  return Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()).toRotationMatrix();
}

/// Force that each UAV exerts on the payload, world frame, from the payload's translational
/// dynamics m_p a = sum_i F_i + F_h - m_p g e_z with the load shared equally.
Vec3 share_world(const VehicleParams& v, const Vec3& accel_mps2, const Vec3& human_force_n) {
  const Vec3 gravity_comp = accel_mps2 + Vec3(0.0, 0.0, v.gravity_mps2);
  return (v.payload_mass_kg * gravity_comp - human_force_n) / v.uav_count();
}


/// Noise- and bias-free reading of sensor i (sensor frame) for a given world-frame share: what
/// the bridge expects a sensor to read.
FtReading ideal_reading(const VehicleParams& v, double mounting_yaw_rad, std::size_t i,
                        const Eigen::Matrix3d& R, const Vec3& share_world_n) {
  const Eigen::Matrix3d sensor_to_body = rotation_z(mounting_yaw_rad);
  const Vec3 force_body = R.transpose() * share_world_n;  // f_i_body = R^T F_i_world
  // Moment of the share about the payload CoM as seen at the sensor: -(rho_i x f_i_body).
  const Vec3 torque_body = -v.attachment_points_m[i].cross(force_body);
  return {sensor_to_body.transpose() * force_body, sensor_to_body.transpose() * torque_body};
}

}  // namespace

Eigen::Matrix3d rotation_body_to_world(const Vec3& attitude_rad) {
  return (Eigen::AngleAxisd(attitude_rad.z(), Vec3::UnitZ()) *
          Eigen::AngleAxisd(attitude_rad.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(attitude_rad.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

ForceSensorModel::ForceSensorModel(const VehicleParams& vehicle, const SensorParams& sensors)
    : vehicle_(vehicle), sensors_(sensors) {
  constexpr const char* where = "ForceSensorModel";
  const int n = vehicle.uav_count();
  if (n < 1) fail(where, "attachment_points_m.size()", n, ">= 1");
  require_size(where, "sensors.force_bias_n", sensors.force_bias_n.size(), n);
  require_size(where, "sensors.torque_bias_nm", sensors.torque_bias_nm.size(), n);
  require_size(where, "sensors.mounting_yaw_rad", sensors.mounting_yaw_rad.size(), n);
  if (!(vehicle.payload_mass_kg >= 0.0)) {
    fail(where, "payload_mass_kg", vehicle.payload_mass_kg, "a value >= 0");
  }
}

std::vector<FtReading> ForceSensorModel::readings(const Vec3& attitude_rad,
                                                  const Vec3& accel_mps2,
                                                  const Vec3& human_force_n,
                                                  const std::vector<Vec3>& force_noise,
                                                  const std::vector<Vec3>& torque_noise) const {
  std::vector<FtReading> out(static_cast<std::size_t>(vehicle_.uav_count()));
  readings(attitude_rad, accel_mps2, human_force_n, force_noise, torque_noise, out);
  return out;
}

void ForceSensorModel::readings(const Vec3& attitude_rad, const Vec3& accel_mps2, const Vec3& human_force_n,
                                std::span<const Vec3> force_noise, std::span<const Vec3> torque_noise,
                                std::span<FtReading> out) const {
  constexpr const char* where = "ForceSensorModel::readings";
  const int n = vehicle_.uav_count();
  // Empty noise lists mean noise-free readings.
  if (!force_noise.empty()) require_size(where, "force_noise", force_noise.size(), n);
  if (!torque_noise.empty()) require_size(where, "torque_noise", torque_noise.size(), n);
  require_size(where, "out", out.size(), n);

  std::vector<Vec3> force_body(out.size()), torque_body(out.size());
  carried(attitude_rad, accel_mps2, human_force_n, force_body, torque_body);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = measured(i, force_body[i], torque_body[i], force_noise.empty() ? nullptr : &force_noise[i],
                      torque_noise.empty() ? nullptr : &torque_noise[i]);
  }
}

void ForceSensorModel::carried(const Vec3& attitude_rad, const Vec3& accel_mps2, const Vec3& human_force_n,
                               std::span<Vec3> force_body_n, std::span<Vec3> torque_body_nm) const {
  const Eigen::Matrix3d R = rotation_body_to_world(attitude_rad);
  const Vec3 share = share_world(vehicle_, accel_mps2, human_force_n);
  for (std::size_t i = 0; i < force_body_n.size(); ++i) {
    force_body_n[i] = R.transpose() * share;  // f_i_body = R^T F_i_world
    // Moment of the share about the payload CoM as seen at the sensor: -(rho_i x f_i_body).
    torque_body_nm[i] = -vehicle_.attachment_points_m[i].cross(force_body_n[i]);
  }
}

FtReading ForceSensorModel::measured(std::size_t i, const Vec3& force_body_n, const Vec3& torque_body_nm,
                                     const Vec3* force_noise, const Vec3* torque_noise) const {
  if (i >= sensors_.force_bias_n.size()) {
    fail("ForceSensorModel::measured", "sensor index", static_cast<double>(i),
         "0.." + std::to_string(vehicle_.uav_count() - 1) + " (one sensor per quadrotor)");
  }
  const Eigen::Matrix3d sensor_to_body = rotation_z(sensors_.mounting_yaw_rad[i]);
  FtReading r{sensor_to_body.transpose() * force_body_n, sensor_to_body.transpose() * torque_body_nm};
  // Bias and noise live in the sensor frame, so they are added after the rotation.
  r.force_n += sensors_.force_bias_n[i];
  r.torque_nm += sensors_.torque_bias_nm[i];
  if (force_noise) r.force_n += *force_noise;
  if (torque_noise) r.torque_nm += *torque_noise;
  return r;
}

WrenchEstimator::WrenchEstimator(const VehicleParams& model, const SensorParams& sensor_geometry,
                                 const BridgeParams& params, double dt_s)
    : model_(model), geometry_(sensor_geometry), params_(params), dt_(dt_s) {
  constexpr const char* where = "WrenchEstimator";
  const int n = model.uav_count();
  if (n < 1) fail(where, "attachment_points_m.size()", n, ">= 1");
  require_size(where, "sensors.mounting_yaw_rad", sensor_geometry.mounting_yaw_rad.size(), n);
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) fail(where, "dt_s", dt_s, "a finite value > 0");
  if (!(params.tare_duration_s >= 0.0) || !std::isfinite(params.tare_duration_s)) {
    fail(where, "bridge.tare_duration_s", params.tare_duration_s, "a finite value >= 0");
  }
  if (!(params.lowpass_time_constant_s >= 0.0) || !std::isfinite(params.lowpass_time_constant_s)) {
    fail(where, "bridge.lowpass_time_constant_s", params.lowpass_time_constant_s,
         "a finite value >= 0 (0 disables the filter)");
  }
  tare_sample_count_ =
      std::max(1, static_cast<int>(std::lround(params.tare_duration_s / dt_s)));
}

WrenchEstimatorState WrenchEstimator::initial_state() const {
  const std::size_t n = static_cast<std::size_t>(model_.uav_count());
  WrenchEstimatorState s;
  s.force_offset_sum.assign(n, Vec3::Zero());
  s.torque_offset_sum.assign(n, Vec3::Zero());
  s.force_bias.assign(n, Vec3::Zero());
  s.torque_bias.assign(n, Vec3::Zero());
  return s;
}

WrenchEstimate WrenchEstimator::update(WrenchEstimatorState& state,
                                       std::span<const FtReading> readings,
                                       const Vec3& attitude_rad, const Vec3& accel_mps2) const {
  constexpr const char* where = "WrenchEstimator::update";
  const int n = model_.uav_count();
  require_size(where, "readings", readings.size(), n);
  const std::size_t count = static_cast<std::size_t>(n);
  if (state.force_offset_sum.size() != count || state.torque_offset_sum.size() != count ||
      state.force_bias.size() != count || state.torque_bias.size() != count) {
    fail(where, "state.force_offset_sum.size()", static_cast<double>(state.force_offset_sum.size()),
         "a state from initial_state() with " + std::to_string(n) + " sensors");
  }
  const Eigen::Matrix3d R = rotation_body_to_world(attitude_rad);

  if (!state.tared) {
    // Taring: whatever the model does not explain without a human force is bias.
    const Vec3 share = share_world(model_, accel_mps2, Vec3::Zero());
    for (std::size_t i = 0; i < count; ++i) {
      const FtReading expected = ideal_reading(model_, geometry_.mounting_yaw_rad[i], i, R, share);
      state.force_offset_sum[i] += readings[i].force_n - expected.force_n;
      state.torque_offset_sum[i] += readings[i].torque_nm - expected.torque_nm;
    }
    ++state.tare_samples;
    if (state.tare_samples >= tare_sample_count_) {
      for (std::size_t i = 0; i < count; ++i) {
        state.force_bias[i] = state.force_offset_sum[i] / state.tare_samples;
        state.torque_bias[i] = state.torque_offset_sum[i] / state.tare_samples;
      }
      state.tared = true;
    }
    return WrenchEstimate{};  // zero wrench, tared = false
  }

  // sum_i F_i = m_p (a + g e_z) - F_h, so F_h = m_p (a + g e_z) - sum_i F_i (world frame).
  Vec3 support = Vec3::Zero();
  Vec3 torque = Vec3::Zero();
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Matrix3d sensor_to_world = R * Eigen::AngleAxisd(geometry_.mounting_yaw_rad[i],
                                                                  Vec3::UnitZ())
                                                    .toRotationMatrix();
    support += sensor_to_world * (readings[i].force_n - state.force_bias[i]);
    torque += sensor_to_world * (readings[i].torque_nm - state.torque_bias[i]);
  }
  const Vec3 gravity_comp = accel_mps2 + Vec3(0.0, 0.0, model_.gravity_mps2);
  const Vec3 force = model_.payload_mass_kg * gravity_comp - support;
  // Diagnostic torque: each reading is -(rho_i x f_i), so their sum is minus the moment the
  // UAVs apply about the payload CoM, i.e. the human moment about the CoM when the payload's
  // angular acceleration is negligible. It is rotated to the world frame.

  if (params_.lowpass_time_constant_s > 0.0) {
    // First-order low-pass, exact discretisation for a held input; unit DC gain. It starts at
    // the first tared estimate so that it adds no start-up transient.
    if (!state.filter_initialised) {
      state.filtered_force_n = force;
      state.filtered_torque_nm = torque;
      state.filter_initialised = true;
    } else {
      const double alpha = 1.0 - std::exp(-dt_ / params_.lowpass_time_constant_s);
      state.filtered_force_n += alpha * (force - state.filtered_force_n);
      state.filtered_torque_nm += alpha * (torque - state.filtered_torque_nm);
    }
  } else {
    state.filtered_force_n = force;
    state.filtered_torque_nm = torque;
    state.filter_initialised = true;
  }
  return WrenchEstimate{state.filtered_force_n, state.filtered_torque_nm, true};
}

}  // namespace tandem::control
