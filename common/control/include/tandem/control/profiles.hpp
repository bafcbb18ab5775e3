// Take-off and landing references: quintic (minimum-jerk) transitions with zero velocity
// and acceleration at both ends (ERRATA E18).
#pragma once

namespace tandem::control {

struct ProfilePoint {
  double value = 0.0;
  double rate = 0.0;
  double accel = 0.0;
};

/// Quintic from `from` to `to` over [0, duration]; clamped outside.
ProfilePoint quintic(double t_s, double duration_s, double from, double to);

}  // namespace tandem::control
