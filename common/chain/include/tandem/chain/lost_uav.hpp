// The mission's answer to a lost UAV (docs/failsafe.md, "A lost agent"): once the plant state
// reports a UAV flying a held command (PlantState.command_held: its agent is lost, the plant
// holds its last rotor command, the allocator flies the others around it), the position
// controller lands: horizontally the person still guides the payload (the reference is the
// person's, as the other failsafes follow the person; while every held UAV's thrust lies near
// its hover share, else the reference comes to rest), vertically the reference comes to rest
// where it was (the admittance with zero force, as the reference coast does), descends at
// control.failsafe.emergency_descent_speed_mps to below the ground and lands (phase landed: on
// the ground the position stage idles the rotors). The descent slows while the person pushes
// (GuidedDescent's rule). When no UAV is held any more (a restarted agent whose commands are
// fresh again: the plant's hold-command handed back), the person's reference is blended back in
// over handback_blend_steps (the landing's difference fades out with a smoothstep), reported as
// land-lost-uav -> normal. Pure and step-driven: no DDS, no clocks.
//
// A horizontal axis whose tilt has almost no authority left (for N = 2 the beam's roll, which
// moves the payload along y: command_limits_held's acceleration limit below
// kCompliantBelowRadps2) does not track the person's path stiffly, which would ask for a roll
// the remaining UAV cannot give (a +-6 m roll limit cycle, measured): there the reference
// starts from the vehicle, and its acceleration pulls it towards the person's path slowly, as
// a critically damped system of time constant kHoldTimeConstantS. Near the ground (below
// kSlowDescentBelowM) the descent waits while the horizontal speed exceeds
// kTouchdownMaxHorizontalMps: a touchdown while sliding is a crash.
#pragma once

#include <array>
#include <optional>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/stages.hpp"

namespace tandem::chain {

class LostUavLanding {
 public:
  explicit LostUavLanding(const control::Params& params);
  /// The reference to fly at the state's step: `reference` itself while no UAV is held, or
  /// once the mission's own landing has begun (reference.phase >= landing: it brings the
  /// payload down already); the landing's from the first state that reports one on.
  msg::Reference step(const msg::Reference& reference, const msg::PlantState& state);
  bool engaged() const { return engaged_step_.has_value(); }
  /// The failsafe's state as reported: "land-lost-uav" (following the person) or
  /// "land-lost-uav-at-rest" (the reference comes to rest where it engaged).
  FailsafeMode landing_mode() const { return follows_person_ ? FailsafeMode::land_lost_uav : FailsafeMode::land_lost_uav_at_rest; }
  TransitionLog& transitions() { return transitions_; }

 private:
  ReferenceCoast coast_;
  double dt_, descent_mps_, ramp_s_;
  std::array<bool, 2> compliant_{};   // x, y: follow the vehicle and brake it, not hold
  std::optional<long long> engaged_step_;
  double descended_m_ = 0.0, descent_speed_mps_ = 0.0;
  int blend_steps_;
  double hover_share_n_;                   // weight / N
  bool follows_person_ = true;             // else the reference comes to rest
  std::optional<int> blend_step_;          // handing back to the person's reference
  msg::Reference last_;                    // the landing's last reference
  std::array<std::array<double, 3>, 3> offset_{};   // its difference at the hand-back: p, v, a
  TransitionLog transitions_;
};

/// "uav 1, uav 2": the UAVs a state reports held (empty: none).
std::string held_uav_names(const msg::PlantState& state);

}  // namespace tandem::chain
