#include "tandem/chain/lost_uav.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace tandem::chain {

namespace {
// The descent ends this far below the ground so that the system really touches down (as the
// mission's landing and the agents' local controller do).
constexpr double kBelowGroundM = 0.05;
// The descent speed is reached (and left) with a constant acceleration over this time: a
// velocity step would ask for a thrust step, and around a held UAV the thrust range left is a
// few newtons (docs/failsafe.md): 0.4 m/s over 1 s is 0.4 m/s^2.
constexpr double kDescentRampS = 1.0;
// An axis is compliant below this tilt acceleration left (rad/s^2): the paper's beam keeps
// about 35 rad/s^2 of pitch and 0.52 of roll around a frozen UAV.
constexpr double kCompliantBelowRadps2 = 1.0;
// A compliant axis is pulled back to where the landing engaged as a critically damped system of
// this time constant: a = -2 v / tau - (p - p_rest) / tau^2. The roll left follows a tilt of a
// few degrees in about a second; this loop is kept slower than that (0.7 s made a +-16 deg
// roll limit cycle after a kill in mid-push along y, 0.5 s oscillated).
constexpr double kHoldTimeConstantS = 0.8;
constexpr double kSlowDescentBelowM = 0.6;
constexpr double kTouchdownMaxHorizontalMps = 0.25;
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
      ramp_s_(kDescentRampS),
      blend_steps_(std::max(1, params.control.failsafe.handback_blend_steps)) {
  // Tilt about body x (roll) moves the payload along y, about body y (pitch) along x.
  const control::CommandLimits held = command_limits_held(params);
  compliant_[0] = held.max_accel_radps2[1] < kCompliantBelowRadps2;
  compliant_[1] = held.max_accel_radps2[0] < kCompliantBelowRadps2;
}

msg::Reference LostUavLanding::step(const msg::Reference& reference, const msg::PlantState& state) {
  const long long k = state.header.step;
  const std::string held = held_uav_names(state);
  if (blend_step_ && !held.empty()) blend_step_.reset();   // lost again during the hand-back
  if (blend_step_) {
    // The agent is back (its commands fresh again, the plant's hold-command handed back): fade
    // the landing's difference from the person's reference out (smoothstep), as the reference
    // coast's hand-back does, so that neither the tilt nor its rate steps.
    const double alpha = static_cast<double>(++*blend_step_) / blend_steps_;
    const double keep = 1.0 - alpha * alpha * alpha * (10.0 - 15.0 * alpha + 6.0 * alpha * alpha);
    msg::Reference r = reference;
    for (int a = 0; a < 3; ++a) {
      r.position_m[a] += keep * offset_[0][a];
      r.velocity_mps[a] += keep * offset_[1][a];
      r.accel_mps2[a] += keep * offset_[2][a];
    }
    if (*blend_step_ >= blend_steps_) {
      blend_step_.reset();
      engaged_step_.reset();
    }
    return r;
  }
  if (engaged_step_ && held.empty()) {
    for (int a = 0; a < 3; ++a) {
      offset_[0][a] = last_.position_m[a] - reference.position_m[a];
      offset_[1][a] = last_.velocity_mps[a] - reference.velocity_mps[a];
      offset_[2][a] = last_.accel_mps2[a] - reference.accel_mps2[a];
    }
    blend_step_ = 0;
    transitions_.add({k, "tandem/state", "land-lost-uav", "normal", "no UAV flies a held command: the person's reference, blended in"});
    return step(reference, state);
  }
  if (!engaged_step_) {
    // The mission's own landing already brings the payload down (and hands nothing back).
    if (held.empty() || reference.phase >= static_cast<std::uint8_t>(control::MissionPhase::landing)) return reference;
    engaged_step_ = k;
    descended_m_ = descent_speed_mps_ = 0.0;
    coast_.start(reference);
    engaged_at_m_ = {state.position_m[0], state.position_m[1]};
    char reason[160];
    std::snprintf(reason, sizeof reason, "%s flies a held command (agent lost): come to rest, descend at %.2f m/s and land",
                  held.c_str(), descent_mps_);
    transitions_.add({k, "tandem/state", "normal", "land-lost-uav", reason});
  }
  msg::Reference r = coast_.next(k, nullptr);   // no push followed: the authority left is for the landing
  for (int a = 0; a < 2; ++a) {
    if (!compliant_[static_cast<std::size_t>(a)]) continue;
    const double rest = engaged_at_m_[static_cast<std::size_t>(a)], p = state.position_m[a], v = state.velocity_mps[a];
    constexpr double tau = kHoldTimeConstantS;
    r.position_m[a] = p;
    r.velocity_mps[a] = v;
    r.accel_mps2[a] = -2.0 * v / tau - (p - rest) / (tau * tau);
  }
  // The descent: its speed ramps to the descent speed (or to zero while it waits near the
  // ground for the horizontal speed to settle).
  const double z_now = r.position_m[2] - descended_m_;
  const bool wait = z_now < kSlowDescentBelowM &&
                    std::hypot(state.velocity_mps[0], state.velocity_mps[1]) > kTouchdownMaxHorizontalMps;
  const double target = wait ? 0.0 : descent_mps_;
  const double step_accel = descent_mps_ / ramp_s_ * dt_;
  double accel = 0.0;
  if (descent_speed_mps_ < target) {
    descent_speed_mps_ = std::min(target, descent_speed_mps_ + step_accel);
    accel = descent_mps_ / ramp_s_;
  } else if (descent_speed_mps_ > target) {
    descent_speed_mps_ = std::max(target, descent_speed_mps_ - step_accel);
    accel = -descent_mps_ / ramp_s_;
  }
  descended_m_ += descent_speed_mps_ * dt_;
  const double target_z = -kBelowGroundM;
  const double z = r.position_m[2] - descended_m_;
  if (z <= target_z) {
    r.position_m[2] = target_z;
    r.velocity_mps[2] = 0.0;
    r.accel_mps2[2] = 0.0;
    r.phase = static_cast<std::uint8_t>(control::MissionPhase::landed);
  } else {
    r.position_m[2] = z;
    r.velocity_mps[2] -= descent_speed_mps_;
    r.accel_mps2[2] -= accel;
    r.phase = static_cast<std::uint8_t>(control::MissionPhase::landing);
  }
  last_ = r;
  return r;
}

}  // namespace tandem::chain
