// Attitude command filter (ERRATA E13): Phi_d through a critically damped second-order
// filter; the attitude loop tracks (Phi_c, Phi_c', Phi_c''). Discretised exactly for a
// piecewise-constant input; with CommandLimits it is the magnitude-, rate- and
// acceleration-limited command filter of command-filtered backstepping (Farrell, Polycarpou,
// Sharma, Dong 2009): while a limit binds, the rate integrates the clamped acceleration.
#pragma once

#include <limits>

#include "tandem/control/params.hpp"

namespace tandem::control {

struct CommandFilterState {
  Vec3 value = Vec3::Zero();   // Phi_c
  Vec3 rate = Vec3::Zero();    // Phi_c'
};

struct FilteredCommand {
  Vec3 value = Vec3::Zero();
  Vec3 rate = Vec3::Zero();
  Vec3 accel = Vec3::Zero();
};

/// What the vehicle can follow, per axis (roll, pitch, yaw): the filtered command's rate and
/// acceleration stay within these (infinity: unlimited, the paper's filter). A command that the
/// rotors cannot follow makes a saturated attitude loop overshoot and, through the position
/// loop, grow a limit cycle (docs/control.md, "Saturation").
struct CommandLimits {
  Vec3 max_rate_radps = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 max_accel_radps2 = Vec3::Constant(std::numeric_limits<double>::infinity());
};

class CommandFilter {
 public:
  CommandFilter(const CommandFilterParams& params, double dt_s, const CommandLimits& limits = {});
  const CommandLimits& limits() const { return limits_; }
  /// True when the command of this state for input u is limited (rate or acceleration) on any
  /// axis: the attitude follows slower than asked (anti-windup of what integrates upstream).
  bool limiting(const CommandFilterState& state, const Vec3& input) const;
  /// The command of the current state for input u: Phi_c'' = w^2 (u - Phi_c) - 2 z w Phi_c'.
  FilteredCommand output(const CommandFilterState& state, const Vec3& input) const;
  /// Advance one period with u held constant.
  void advance(CommandFilterState& state, const Vec3& input) const;

 private:
  CommandFilterParams params_;
  CommandLimits limits_;
  double dt_;
  Eigen::Matrix2d phi_;
  Eigen::Vector2d gamma_;
};

}  // namespace tandem::control
