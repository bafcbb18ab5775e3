// What a flight leaves behind: the trajectory table (every `log_every` steps) and the summary
// metrics (over every step). Shared by tandem-sim and the distributed plant so that both write
// the same trajectory.csv and summary.json.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "tandem/control/params.hpp"
#include "tandem/control/scenario.hpp"
#include "tandem/msg/messages.hpp"

namespace tandem::chain {

/// Everything known about control step k once its rotor commands are in.
struct StepRecord {
  const msg::PlantState& state;
  const msg::Reference& reference;
  const msg::AttitudeSetpoint& setpoint;
  const msg::WrenchCmd& wrench;
  const std::vector<msg::RotorCmd>& rotor_commands;   // ordered by uav id 1..N
  control::Vec3 human_force_n;                         // the true force applied in step k
};

struct FlightSummary {
  std::array<double, 3> final_position_m{};
  double max_position_error_m = 0.0;          // after take-off
  double rms_position_error_m = 0.0;          // after take-off
  double max_tilt_deg = 0.0;
  double peak_thrust_n = 0.0;
  double rotor_speed_min_radps = 0.0;
  double rotor_speed_max_radps = 0.0;
  double rotor_saturation_fraction = 0.0;     // airborne rotor samples at a speed limit
  std::array<double, 3> kv_final{};
  std::array<double, 3> force_impulse_ns{};   // integral of the gated force
  bool diverged = false;
  double min_altitude_m = 0.0;                // after take-off
  double max_descent_speed_mps = 0.0;
  std::optional<double> touchdown_speed_mps;  // vertical speed at the last touchdown
  bool crashed = false;
  long long steps = 0;
};

class FlightLog {
 public:
  FlightLog(const control::Params& params, const control::Scenario& scenario);

  /// Call once per step, in step order.
  void record(const StepRecord& record);

  const std::vector<std::string>& columns() const { return columns_; }
  const std::vector<std::vector<double>>& rows() const { return rows_; }
  const FlightSummary& summary() const { return summary_; }
  int log_every_steps() const { return log_every_; }

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<double>> rows_;
  FlightSummary summary_;
  int uav_count_;
  int log_every_;
  control::RotorParams rotor_;
  double dt_;
  // running statistics
  double error_sq_sum_ = 0.0;
  long long error_samples_ = 0;
  long long rotor_samples_ = 0;
  long long rotor_saturated_ = 0;
  bool airborne_once_ = false;
  bool was_on_ground_ = true;
  double previous_vz_ = 0.0;
  bool first_ = true;
};

}  // namespace tandem::chain
