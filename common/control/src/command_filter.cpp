#include "parameter_error.hpp"
#include "tandem/control/command_filter.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

namespace tandem::control {
namespace {

[[noreturn]] void reject(const std::string& name, double value, const char* expected) {
  detail::reject_parameter("CommandFilter", name, value, expected);
}

}  // namespace

CommandFilter::CommandFilter(const CommandFilterParams& params, double dt_s, const CommandLimits& limits)
    : params_(params), limits_(limits), dt_(dt_s) {
  for (int i = 0; i < 3; ++i) {
    if (!(limits.max_rate_radps[i] > 0.0)) reject("max_rate_radps", limits.max_rate_radps[i], "> 0 (infinity: unlimited)");
    if (!(limits.max_accel_radps2[i] > 0.0))
      reject("max_accel_radps2", limits.max_accel_radps2[i], "> 0 (infinity: unlimited)");
  }
  const double w = params_.natural_freq_radps;
  const double zeta = params_.damping_ratio;
  if (!(w > 0.0) || !std::isfinite(w)) reject("natural_freq_radps", w, "> 0 and finite");
  if (!(zeta > 0.0) || !std::isfinite(zeta)) reject("damping_ratio", zeta, "> 0 and finite");
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) reject("dt_s", dt_s, "> 0 and finite");
  // E13: x = [Phi_c, Phi_c'], x' = [[0, 1], [-w^2, -2 zeta w]] x + [0, w^2] u. Exact for u held
  // over the period: exp([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, 1]].
  Eigen::Matrix3d aug = Eigen::Matrix3d::Zero();
  aug(0, 1) = 1.0;
  aug(1, 0) = -w * w;
  aug(1, 1) = -2.0 * zeta * w;
  aug(1, 2) = w * w;
  const Eigen::Matrix3d e = (aug * dt_s).exp();
  phi_ = e.topLeftCorner<2, 2>();
  gamma_ = e.topRightCorner<2, 1>();
}

namespace {
// The limited filter's acceleration on one axis: the linear filter's, clamped so that the rate
// reaches at most its limit within one period and the acceleration stays within its own. Toward
// the input the rate is also held to sqrt(2 a |u - x|), the fastest approach from which the
// limited acceleration still stops at the input (ArduPilot's sqrt_controller shaping): a
// rate-limited command that cannot brake in time overshoots by v^2 / 2a (6.7 deg of roll at
// 1 rad/s), and through the position loop that overshoot grows into a limit cycle.
double limited_accel(double linear_accel, double value, double rate, double input, double max_rate, double max_accel, double dt) {
  double upper = max_rate, lower = -max_rate;
  if (std::isfinite(max_accel)) {
    const double approach = std::sqrt(2.0 * max_accel * std::abs(input - value));
    if (input > value) upper = std::min(upper, approach);
    if (input < value) lower = std::max(lower, -approach);
  }
  const double toward_limit_hi = (upper - rate) / dt;
  const double toward_limit_lo = (lower - rate) / dt;
  return std::clamp(std::clamp(linear_accel, std::min(toward_limit_lo, toward_limit_hi), std::max(toward_limit_lo, toward_limit_hi)),
                    -max_accel, max_accel);
}
}  // namespace

FilteredCommand CommandFilter::output(const CommandFilterState& state, const Vec3& input) const {
  const double w = params_.natural_freq_radps;
  const double zeta = params_.damping_ratio;
  FilteredCommand cmd;
  cmd.value = state.value;
  cmd.rate = state.rate;
  // E13: the filter's own second derivative stands in for the undefined Phi_d''.
  cmd.accel = w * w * (input - state.value) - 2.0 * zeta * w * state.rate;
  for (int i = 0; i < 3; ++i) {
    cmd.accel[i] = limited_accel(cmd.accel[i], state.value[i], state.rate[i], input[i], limits_.max_rate_radps[i], limits_.max_accel_radps2[i], dt_);
  }
  return cmd;
}

bool CommandFilter::limiting(const CommandFilterState& state, const Vec3& input) const {
  const double w = params_.natural_freq_radps;
  const double zeta = params_.damping_ratio;
  for (int i = 0; i < 3; ++i) {
    const double linear = w * w * (input[i] - state.value[i]) - 2.0 * zeta * w * state.rate[i];
    if (limited_accel(linear, state.value[i], state.rate[i], input[i], limits_.max_rate_radps[i], limits_.max_accel_radps2[i], dt_) != linear) return true;
  }
  return false;
}

void CommandFilter::advance(CommandFilterState& state, const Vec3& input) const {
  const double w = params_.natural_freq_radps;
  const double zeta = params_.damping_ratio;
  for (int i = 0; i < 3; ++i) {
    const double linear = w * w * (input[i] - state.value[i]) - 2.0 * zeta * w * state.rate[i];
    const double accel = limited_accel(linear, state.value[i], state.rate[i], input[i], limits_.max_rate_radps[i], limits_.max_accel_radps2[i], dt_);
    if (accel == linear) {
      // Within the limits: the exact discretisation of the linear filter.
      const Eigen::Vector2d next =
          phi_ * Eigen::Vector2d(state.value[i], state.rate[i]) + gamma_ * input[i];
      state.value[i] = next[0];
      state.rate[i] = next[1];
    } else {
      // A limit binds: the acceleration is held over the period (exact for a constant one).
      state.value[i] += state.rate[i] * dt_ + 0.5 * accel * dt_ * dt_;
      state.rate[i] += accel * dt_;
    }
  }
}

}  // namespace tandem::control
