// Pure failsafe rules of the actuator agents that do not need the rest of the chain:
// the loss-of-control watchdog and the thrust ramp after the plant state is lost
// (docs/failsafe.md). Each agent evaluates them on the same plant state, so all agree.
#pragma once

#include <optional>
#include <string>

#include "tandem/control/params.hpp"

namespace tandem::control {

/// Trips when the vehicle tilts or rolls/pitches faster than a healthy chain ever flies it:
/// the chain is oscillating or diverging (e.g. too much delay in the loop) and no longer has
/// control. Yaw rate is not checked (the payload may turn slowly under a human torque).
class LossOfControlWatchdog {
 public:
  explicit LossOfControlWatchdog(const FailsafeParams& params);
  /// Why control is lost at this attitude [roll, pitch, yaw] and body rate [p, q, r], or
  /// nothing. Non-finite input trips it too: a state nobody can fly on.
  std::optional<std::string> check(const Vec3& attitude_rad, const Vec3& body_rate_radps) const;

 private:
  double max_tilt_rad_;
  double max_rate_radps_;
};

/// Scale of the held rotor speeds `since_loss_s` after the plant state was lost: 1 while
/// holding (`state_loss_hold_s`), then the thrust (∝ speed²) ramps linearly to zero over
/// `state_loss_ramp_s`, so the speed scale is sqrt of the thrust fraction; 0 afterwards.
double state_loss_speed_scale(const FailsafeParams& params, double since_loss_s);

}  // namespace tandem::control
