#include "tandem/chain/flight_log.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tandem/control/reference_generator.hpp"

namespace tandem::chain {

namespace {
constexpr double kRadToDeg = 180.0 / control::kPi;
constexpr double kDivergedPositionM = 1.0e3;
constexpr double kCrashAltitudeM = 0.05;
constexpr double kCrashSpeedMps = 0.5;
constexpr double kCrashTiltDeg = 60.0;
constexpr double kTrajectoryRateHz = 100.0;
}  // namespace

FlightLog::FlightLog(const control::Params& params, const control::Scenario& /*scenario*/)
    : uav_count_(params.plant.vehicle.uav_count()),
      log_every_(std::max(1, static_cast<int>(std::lround(params.control.rate_hz / kTrajectoryRateHz)))),
      rotor_(params.plant.vehicle.rotor),
      dt_(params.control.dt_s()) {
  columns_ = {"t_s",        "x_m",           "y_m",           "z_m",          "vx_mps",      "vy_mps",
              "vz_mps",     "phi_rad",       "theta_rad",     "psi_rad",      "p_radps",     "q_radps",
              "r_radps",    "x_ref_m",       "y_ref_m",       "z_ref_m",      "phi_des_rad", "theta_des_rad",
              "psi_des_rad", "u_th_n",       "u_m1_nm",       "u_m2_nm",      "u_m3_nm",     "fh_x_n",
              "fh_y_n",     "fh_z_n",        "kv1",           "kv2",          "kv3"};
  for (int i = 1; i <= uav_count_; ++i) {
    for (int j = 1; j <= 4; ++j) columns_.push_back("w_" + std::to_string(i) + "_" + std::to_string(j) + "_radps");
  }
  for (const char* extra : {"vx_ref_mps", "vy_ref_mps", "vz_ref_mps", "phi_cmd_rad", "theta_cmd_rad", "psi_cmd_rad",
                            "fh_gated_x_n", "fh_gated_y_n", "fh_gated_z_n", "phase", "control_mode"}) {
    columns_.push_back(extra);
  }
  summary_.rotor_speed_min_radps = std::numeric_limits<double>::infinity();
  summary_.rotor_speed_max_radps = -std::numeric_limits<double>::infinity();
  summary_.min_altitude_m = std::numeric_limits<double>::infinity();
}

void FlightLog::record(const StepRecord& r) {
  const auto& s = r.state;
  const long long k = s.header.step;
  FlightSummary& sum = summary_;
  sum.steps = k + 1;

  const double tilt_deg = std::acos(std::clamp(std::cos(s.attitude_rad[0]) * std::cos(s.attitude_rad[1]), -1.0, 1.0)) * kRadToDeg;
  bool finite = true;
  for (double v : s.position_m) finite = finite && std::isfinite(v);
  for (double v : s.attitude_rad) finite = finite && std::isfinite(v);
  const double dist = std::hypot(s.position_m[0], s.position_m[1], s.position_m[2]);
  if (!finite || dist > kDivergedPositionM || tilt_deg > 90.0) sum.diverged = true;

  sum.final_position_m = s.position_m;
  sum.max_tilt_deg = std::max(sum.max_tilt_deg, tilt_deg);
  sum.peak_thrust_n = std::max(sum.peak_thrust_n, r.wrench.thrust_n);
  sum.kv_final = r.setpoint.kv_hat;
  sum.force_impulse_ns = r.reference.gated_impulse_ns;

  const auto phase = static_cast<control::MissionPhase>(r.reference.phase);
  // Tracking error while flying after take-off (on the ground after landing the reference lies
  // below the ground by design, see docs/control.md).
  if (phase >= control::MissionPhase::interactive && !s.on_ground) {
    const double e = std::hypot(r.reference.position_m[0] - s.position_m[0], r.reference.position_m[1] - s.position_m[1],
                                r.reference.position_m[2] - s.position_m[2]);
    sum.max_position_error_m = std::max(sum.max_position_error_m, e);
    error_sq_sum_ += e * e;
    ++error_samples_;
    sum.rms_position_error_m = std::sqrt(error_sq_sum_ / static_cast<double>(error_samples_));
    sum.min_altitude_m = std::min(sum.min_altitude_m, s.position_m[2]);
  }

  // Descent, touchdown and crash: the vertical speed of the step before contact is the speed
  // at touchdown (contact itself zeroes the velocity).
  const double vz = s.velocity_mps[2];
  if (!s.on_ground) {
    airborne_once_ = true;
    sum.max_descent_speed_mps = std::max(sum.max_descent_speed_mps, -vz);
    const double speed = std::hypot(s.velocity_mps[0], s.velocity_mps[1], s.velocity_mps[2]);
    if (s.position_m[2] < kCrashAltitudeM && speed > kCrashSpeedMps && vz < 0.0) sum.crashed = true;
  } else if (!was_on_ground_ && airborne_once_) {
    sum.touchdown_speed_mps = std::max(0.0, -previous_vz_);
    if (-previous_vz_ > kCrashSpeedMps) sum.crashed = true;
  }
  if (tilt_deg > kCrashTiltDeg) sum.crashed = true;
  was_on_ground_ = s.on_ground;
  previous_vz_ = vz;

  for (const auto& c : r.rotor_commands) {
    for (double w : c.rotor_speed_radps) {
      sum.rotor_speed_min_radps = std::min(sum.rotor_speed_min_radps, w);
      sum.rotor_speed_max_radps = std::max(sum.rotor_speed_max_radps, w);
      if (!s.on_ground) {
        ++rotor_samples_;
        if (w <= rotor_.speed_min_radps || w >= rotor_.speed_max_radps) ++rotor_saturated_;
      }
    }
  }
  sum.rotor_saturation_fraction =
      rotor_samples_ ? static_cast<double>(rotor_saturated_) / static_cast<double>(rotor_samples_) : 0.0;
  if (!std::isfinite(sum.min_altitude_m)) sum.min_altitude_m = s.position_m[2];
  first_ = false;

  if (k % log_every_ != 0) return;
  std::vector<double> row;
  row.reserve(columns_.size());
  row.push_back(static_cast<double>(k) * dt_);
  for (double v : s.position_m) row.push_back(v);
  for (double v : s.velocity_mps) row.push_back(v);
  for (double v : s.attitude_rad) row.push_back(v);
  for (double v : s.body_rate_radps) row.push_back(v);
  for (double v : r.reference.position_m) row.push_back(v);
  for (double v : r.setpoint.attitude_des_rad) row.push_back(v);
  row.push_back(r.wrench.thrust_n);
  for (double v : r.wrench.moment_nm) row.push_back(v);
  for (int a = 0; a < 3; ++a) row.push_back(r.human_force_n(a));
  for (double v : r.setpoint.kv_hat) row.push_back(v);
  for (const auto& c : r.rotor_commands) {
    for (double w : c.rotor_speed_radps) row.push_back(std::clamp(w, rotor_.speed_min_radps, rotor_.speed_max_radps));
  }
  for (double v : r.reference.velocity_mps) row.push_back(v);
  for (double v : r.setpoint.attitude_cmd_rad) row.push_back(v);
  for (double v : r.reference.gated_force_n) row.push_back(v);
  row.push_back(static_cast<double>(r.reference.phase));
  // Who flew this step: 0 the chain, else the highest failsafe mode of an agent (RotorMode).
  int mode = 0;
  for (const auto& c : r.rotor_commands) mode = std::max(mode, static_cast<int>(c.mode));
  row.push_back(static_cast<double>(mode));
  rows_.push_back(std::move(row));
}

}  // namespace tandem::chain
