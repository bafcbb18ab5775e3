#include "tandem/chain/lost_uav.hpp"

#include "tandem/chain/emergency.hpp"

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
// A compliant axis is pulled towards the person's path as a critically damped system of
// this time constant: a = a_ref - 2 (v - v_ref) / tau - (p - p_ref) / tau^2. The roll left follows a tilt of a
// few degrees in about a second; this loop is kept slower than that (0.7 s made a +-16 deg
// roll limit cycle after a kill in mid-push along y, 0.5 s oscillated).
constexpr double kHoldTimeConstantS = 0.8;
constexpr double kSlowDescentBelowM = 0.6;
// The person is followed only while every held UAV's thrust lies within this of its hover share
// (weight / N): around it the thrust range left holds the weight with margin to tilt
// (docs/failsafe.md, "The authority left": about 2 F - 1.6 / + 2.0 N for N = 2). Further out
// (held in the take-off's or the climb's acceleration) a followed push tilted the vehicle out of
// the thrust left and it came down sliding (touchdown 1.19 m/s after a kill at 7.3 s, measured):
// there the reference comes to rest instead.
constexpr double kFollowWithinHoverShareN = 0.5;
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
      blend_steps_(std::max(1, params.control.failsafe.handback_blend_steps)),
      hover_share_n_(params.controller_model.total_mass_kg() * params.controller_model.gravity_mps2 /
                     std::max(1, params.controller_model.uav_count())) {
  // Tilt about body x (roll) moves the payload along y, about body y (pitch) along x.
  const control::CommandLimits held = command_limits_held(params);
  compliant_[0] = held.max_accel_radps2[1] < kCompliantBelowRadps2;
  compliant_[1] = held.max_accel_radps2[0] < kCompliantBelowRadps2;
}

msg::Reference LostUavLanding::step(const msg::Reference& reference, const msg::PlantState& state) {
  const long long k = state.header.step;
  // The names are built only for the transition's text: step() runs every period.
  const bool held = any_held(state);
  if (blend_step_ && held) blend_step_.reset();   // lost again during the hand-back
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
  if (engaged_step_ && !held) {
    for (int a = 0; a < 3; ++a) {
      offset_[0][a] = last_.position_m[a] - reference.position_m[a];
      offset_[1][a] = last_.velocity_mps[a] - reference.velocity_mps[a];
      offset_[2][a] = last_.accel_mps2[a] - reference.accel_mps2[a];
    }
    blend_step_ = 0;
    transitions_.add({k, "tandem/state", landing_mode(), FailsafeMode::normal,
                      "no UAV flies a held command: the person's reference, blended in"});
    return step(reference, state);
  }
  if (!engaged_step_) {
    // The mission's own landing already brings the payload down (and hands nothing back).
    if (!held || reference.phase >= static_cast<std::uint8_t>(control::MissionPhase::landing)) return reference;
    engaged_step_ = k;
    descended_m_ = descent_speed_mps_ = 0.0;
    follows_person_ = true;
    for (std::size_t i = 0; i < state.command_held.size(); ++i) {
      if (state.command_held[i] && !(std::abs(state.held_thrust_n[i] - hover_share_n_) <= kFollowWithinHoverShareN)) {
        follows_person_ = false;
      }
    }
    coast_.start(reference);
    char reason[256];
    std::snprintf(reason, sizeof reason, "%s flies a held command (agent lost): %s, descend at %.2f m/s and land",
                  held_uav_names(state).c_str(), follows_person_ ? "follow the person" : "come to rest (held thrust far from its hover share)",
                  descent_mps_);
    transitions_.add({k, "tandem/state", FailsafeMode::normal, landing_mode(), reason});
  }
  // Horizontally the person still guides the payload: the reference is the person's (the
  // admittance's, which goes on integrating the push). A compliant axis follows it as a
  // critically damped system from where the vehicle is (the roll left cannot hold it stiffly);
  // vertically the reference comes to rest where it was (the coast of the admittance with zero
  // force) and descends.
  const msg::Reference rest = coast_.next(k, nullptr);
  const msg::Reference& guide = follows_person_ ? reference : rest;
  msg::Reference r = guide;
  r.position_m[2] = rest.position_m[2];
  r.velocity_mps[2] = rest.velocity_mps[2];
  r.accel_mps2[2] = rest.accel_mps2[2];
  for (int a = 0; a < 2; ++a) {
    if (!compliant_[static_cast<std::size_t>(a)]) continue;
    const double p = state.position_m[a], v = state.velocity_mps[a];
    constexpr double tau = kHoldTimeConstantS;
    r.position_m[a] = p;
    r.velocity_mps[a] = v;
    r.accel_mps2[a] = guide.accel_mps2[a] - 2.0 * (v - guide.velocity_mps[a]) / tau -
                      (p - guide.position_m[a]) / (tau * tau);
  }
  // The descent: its speed ramps to the descent speed, slower while the person pushes
  // (GuidedDescent's rule: paused above its speed), and to zero while it waits near the ground
  // for the vehicle's horizontal speed to settle.
  const double z_now = r.position_m[2] - descended_m_;
  const bool wait = z_now < kSlowDescentBelowM &&
                    std::hypot(state.velocity_mps[0], state.velocity_mps[1]) > kTouchdownMaxHorizontalMps;
  const double pushed = std::hypot(guide.velocity_mps[0], guide.velocity_mps[1]);
  const double target =
      wait ? 0.0 : descent_mps_ * std::clamp(1.0 - pushed / GuidedDescent::kPauseSpeedMps, 0.0, 1.0);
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
