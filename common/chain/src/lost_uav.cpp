#include "tandem/chain/lost_uav.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

namespace tandem::chain {

namespace {
// The descent ends this far below the ground so that the system really touches down (as the
// mission's landing and the agents' local controller do).
constexpr double kBelowGroundM = 0.05;
// The descent speed is reached with a constant acceleration over this time: a velocity step
// would ask for a thrust step, and around a held UAV the thrust range left is a few newtons
// (docs/failsafe.md): 0.4 m/s over 1 s is 0.4 m/s^2.
constexpr double kDescentRampS = 1.0;
}  // namespace

std::string held_uav_names(const msg::PlantState& state) {
  std::string names;
  for (std::size_t i = 0; i < state.command_held.size(); ++i) {
    if (!state.command_held[i]) continue;
    if (!names.empty()) names += ", ";
    names += "uav " + std::to_string(i + 1);
  }
  return names;
}

LostUavLanding::LostUavLanding(const control::Params& params)
    : coast_(params),
      dt_(params.control.dt_s()),
      descent_mps_(params.control.failsafe.emergency_descent_speed_mps),
      ramp_s_(kDescentRampS) {}

msg::Reference LostUavLanding::step(const msg::Reference& reference, const msg::PlantState& state) {
  const long long k = state.header.step;
  if (!engaged_step_) {
    const std::string held = held_uav_names(state);
    if (held.empty()) return reference;
    engaged_step_ = k;
    coast_.start(reference);
    char reason[160];
    std::snprintf(reason, sizeof reason, "%s flies a held command (agent lost): come to rest, descend at %.2f m/s and land",
                  held.c_str(), descent_mps_);
    transitions_.add({k, "tandem/state", "normal", "land-lost-uav", reason});
  }
  msg::Reference r = coast_.next(k);
  const double t = static_cast<double>(k - *engaged_step_) * dt_;
  // Descent offset: constant acceleration to the descent speed over ramp_s_, then constant.
  const double accel = descent_mps_ / ramp_s_;
  double drop, speed, drop_accel;
  if (t < ramp_s_) {
    drop = 0.5 * accel * t * t;
    speed = accel * t;
    drop_accel = accel;
  } else {
    drop = descent_mps_ * (t - 0.5 * ramp_s_);
    speed = descent_mps_;
    drop_accel = 0.0;
  }
  const double target_z = -kBelowGroundM;
  const double z = r.position_m[2] - drop;
  if (z <= target_z) {
    r.position_m[2] = target_z;
    r.velocity_mps[2] = 0.0;
    r.accel_mps2[2] = 0.0;
    r.phase = static_cast<std::uint8_t>(control::MissionPhase::landed);
  } else {
    r.position_m[2] = z;
    r.velocity_mps[2] -= speed;
    r.accel_mps2[2] -= drop_accel;
    r.phase = static_cast<std::uint8_t>(control::MissionPhase::landing);
  }
  return r;
}

}  // namespace tandem::chain
