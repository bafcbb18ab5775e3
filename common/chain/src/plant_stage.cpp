// The plant stage: the world (plant.engine) with the scenario's and the live pushes, the
// sensors' bias and noise, and what a held command applies. Its own source, so that a service
// that does not fly the plant does not link the world's engines.
#include <algorithm>
#include <array>
#include <span>
#include <stdexcept>
#include <string>

#include "by_id.hpp"
#include "message_fields.hpp"
#include "tandem/chain/stages.hpp"

namespace tandem::chain {

using detail::by_id;
using detail::vec;

// ---------------------------------------------------------------- plant

PlantStage::PlantStage(const control::Params& params, const control::Scenario& scenario)
    : params_(params),
      scenario_(scenario),
      dt_(params.control.dt_s()),
      mixer_(params.plant.vehicle.arm_length_m, params.plant.vehicle.rotor),
      sensors_(params.plant.vehicle, params.plant.sensors),
      world_(world::make_world(params, scenario.initial_position_m)),
      noise_rng_(params.plant.sensors.noise_seed) {
  human_force_ = scenario_.human_force_at_step(step_, dt_);
}

msg::PlantState PlantStage::state_message() const {
  const control::RigidBodyState& state = world_->state();
  msg::PlantState m;
  m.header.step = step_;
  m.time_s = time_s();
  m.position_m = to_array(state.position_m);
  m.velocity_mps = to_array(state.velocity_mps);
  m.attitude_rad = to_array(state.attitude_rad);
  m.euler_rate_radps = to_array(world_->euler_rates());
  m.body_rate_radps = to_array(world_->body_rates());
  // What an IMU would measure now (the world says how it comes about).
  Vec3 accel, angular_accel;
  world_->accelerations(human_force_, accel, angular_accel);
  m.accel_mps2 = to_array(accel);
  m.angular_accel_radps2 = to_array(angular_accel);
  m.human_force_n = to_array(human_force_);
  m.on_ground = state.on_ground;
  return m;
}

const std::vector<msg::FtRaw>& PlantStage::sensor_messages(const msg::PlantState& s) {
  const int n = params_.plant.vehicle.uav_count();
  const auto& sp = params_.plant.sensors;
  std::array<Vec3, control::kMaxUavs> force_noise, torque_noise;
  std::fill_n(force_noise.begin(), n, Vec3::Zero());
  std::fill_n(torque_noise.begin(), n, Vec3::Zero());
  for (int i = 0; i < n; ++i) {
    if (sp.force_noise_std_n > 0.0) {
      for (int a = 0; a < 3; ++a) force_noise[i](a) = sp.force_noise_std_n * unit_normal_(noise_rng_);
    }
    if (sp.torque_noise_std_nm > 0.0) {
      for (int a = 0; a < 3; ++a) torque_noise[i](a) = sp.torque_noise_std_nm * unit_normal_(noise_rng_);
    }
  }
  const auto count = static_cast<std::size_t>(n);
  readings_.resize(count);
  force_body_.resize(count);
  torque_body_.resize(count);
  // The wrenches the world says each sensor carries, with the sensors' bias and noise.
  world_->sensor_wrenches(human_force_, vec(s.accel_mps2), force_body_, torque_body_);
  for (std::size_t i = 0; i < count; ++i) {
    readings_[i] = sensors_.measured(i, force_body_[i], torque_body_[i], &force_noise[i], &torque_noise[i]);
  }
  const auto& readings = readings_;
  std::vector<msg::FtRaw>& out = sensor_out_;
  out.resize(count);
  for (int i = 0; i < n; ++i) {
    out[i].sensor_id = static_cast<std::uint8_t>(i + 1);
    out[i].header.step = step_;
    detail::ft_reading_fields().to_message(readings[i], out[i]);
  }
  return out;
}

void PlantStage::apply(const std::vector<msg::RotorCmd>& commands) {
  const int n = params_.plant.vehicle.uav_count();
  const auto ordered = by_id(commands, n, [](const msg::RotorCmd& c) { return int(c.uav_id); }, "rotor commands");
  const auto& rotor = params_.plant.vehicle.rotor;
  std::array<Vec4, control::kMaxUavs> speeds;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 4; ++j) {
      speeds[i](j) = std::clamp(ordered[i]->rotor_speed_radps[j], rotor.speed_min_radps, rotor.speed_max_radps);
    }
  }
  applied_uav_wrench_.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) applied_uav_wrench_[static_cast<std::size_t>(i)] = mixer_.wrench_from_speeds(speeds[i]);
  world_->step(std::span<const Vec4>(speeds.data(), static_cast<std::size_t>(n)), human_force_, dt_);
  ++step_;
  human_force_ = scenario_.human_force_at_step(step_, dt_);
}

void PlantStage::mark_held(msg::PlantState& state, int uav_index) const {
  if (uav_index < 0 || uav_index >= params_.plant.vehicle.uav_count() || uav_index >= control::kMaxUavs) {
    throw std::invalid_argument("mark_held: uav index " + std::to_string(uav_index) + " is out of range: expected 0.." +
                                std::to_string(params_.plant.vehicle.uav_count() - 1));
  }
  const auto i = static_cast<std::size_t>(uav_index);
  // Before the first step nothing was applied: the rotors stand still.
  const Vec4 w = i < applied_uav_wrench_.size() ? applied_uav_wrench_[i] : Vec4::Zero();
  state.command_held[i] = true;
  state.held_thrust_n[i] = w(0);
  for (int a = 0; a < 3; ++a) state.held_moment_nm[3 * i + a] = w(1 + a);
}


}  // namespace tandem::chain
