// The mission's answer to a lost UAV (docs/failsafe.md, "A lost agent"): once the plant state
// reports a UAV flying a held command (PlantState.command_held: its agent is lost, the plant
// holds its last rotor command, the allocator flies the others around it), the position
// controller no longer flies the person's reference: the reference comes to rest from where it
// was (the admittance with zero force, as the reference coast does), descends at
// control.failsafe.emergency_descent_speed_mps to below the ground and lands (phase landed:
// on the ground the position stage idles the rotors). Latched: a UAV that was lost once is not
// trusted again in that flight. Pure and step-driven: no DDS, no clocks.
#pragma once

#include <optional>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/stages.hpp"

namespace tandem::chain {

class LostUavLanding {
 public:
  explicit LostUavLanding(const control::Params& params);
  /// The reference to fly at the state's step: `reference` itself while no UAV was ever held;
  /// the landing's from the first state that reports one on.
  msg::Reference step(const msg::Reference& reference, const msg::PlantState& state);
  bool engaged() const { return engaged_step_.has_value(); }
  TransitionLog& transitions() { return transitions_; }

 private:
  ReferenceCoast coast_;
  double dt_, descent_mps_, ramp_s_;
  std::optional<long long> engaged_step_;
  TransitionLog transitions_;
};

/// "uav 1, uav 2": the UAVs a state reports held (empty: none).
std::string held_uav_names(const msg::PlantState& state);

}  // namespace tandem::chain
