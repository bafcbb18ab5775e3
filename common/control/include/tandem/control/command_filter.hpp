// Attitude command filter (ERRATA E13): Phi_d through a critically damped second-order
// filter; the attitude loop tracks (Phi_c, Phi_c', Phi_c''). Discretised exactly for a
// piecewise-constant input.
#pragma once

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

class CommandFilter {
 public:
  CommandFilter(const CommandFilterParams& params, double dt_s);
  /// The command of the current state for input u: Phi_c'' = w^2 (u - Phi_c) - 2 z w Phi_c'.
  FilteredCommand output(const CommandFilterState& state, const Vec3& input) const;
  /// Advance one period with u held constant.
  void advance(CommandFilterState& state, const Vec3& input) const;

 private:
  CommandFilterParams params_;
  Eigen::Matrix2d phi_;
  Eigen::Vector2d gamma_;
};

}  // namespace tandem::control
