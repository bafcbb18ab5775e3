// A scenario: the mission profile and the human forces applied to the payload.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "tandem/control/params.hpp"

namespace tandem::control {

/// A rectangular pulse of human force on the payload, world frame.
struct ForcePulse {
  double start_s = 0.0;
  double duration_s = 0.0;
  Vec3 force_n = Vec3::Zero();
};

struct TakeoffSpec {
  double altitude_m = 1.5;
  double duration_s = 4.0;     // quintic from the initial altitude (ERRATA E18)
};

struct LandingSpec {
  double start_s = 0.0;
  double duration_s = 4.0;     // quintic from the altitude at start_s to the ground
  /// The quintic ends this far below the ground so that the system really touches down.
  double target_below_ground_m = 0.05;
};

struct Scenario {
  std::string name;
  double duration_s = 10.0;
  Vec3 initial_position_m = Vec3::Zero();   // on the ground
  TakeoffSpec takeoff{};
  std::vector<ForcePulse> forces{};
  std::optional<LandingSpec> landing{};

  /// Sum of the pulses active during control step k of period dt. Pulse edges are rounded to
  /// whole steps, so a pulse of duration D lasts exactly round(D / dt) steps.
  Vec3 human_force_at_step(long long step, double dt_s) const {
    Vec3 f = Vec3::Zero();
    for (const ForcePulse& p : forces) {
      const long long first = std::llround(p.start_s / dt_s);
      const long long last = std::llround((p.start_s + p.duration_s) / dt_s);  // exclusive
      if (step >= first && step < last) f += p.force_n;
    }
    return f;
  }
};

}  // namespace tandem::control
