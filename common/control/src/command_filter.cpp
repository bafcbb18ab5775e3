#include "parameter_error.hpp"
#include "tandem/control/command_filter.hpp"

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

CommandFilter::CommandFilter(const CommandFilterParams& params, double dt_s) : params_(params) {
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

FilteredCommand CommandFilter::output(const CommandFilterState& state, const Vec3& input) const {
  const double w = params_.natural_freq_radps;
  const double zeta = params_.damping_ratio;
  FilteredCommand cmd;
  cmd.value = state.value;
  cmd.rate = state.rate;
  // E13: the filter's own second derivative stands in for the undefined Phi_d''.
  cmd.accel = w * w * (input - state.value) - 2.0 * zeta * w * state.rate;
  return cmd;
}

void CommandFilter::advance(CommandFilterState& state, const Vec3& input) const {
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d next =
        phi_ * Eigen::Vector2d(state.value[i], state.rate[i]) + gamma_ * input[i];
    state.value[i] = next[0];
    state.rate[i] = next[1];
  }
}

}  // namespace tandem::control
