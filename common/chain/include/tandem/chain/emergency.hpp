// An actuator agent's local emergency controller (docs/failsafe.md): when the chain above the
// agents (position controller, attitude controller or allocator) is lost, every agent runs the
// same control library on the plant state — hold where the system was, then descend at a
// bounded speed, land and idle the rotors — and applies only its own slice. The agents compute
// the same thing from the same state, so they stay consistent without talking to each other.
#pragma once

#include <optional>

#include "tandem/chain/stages.hpp"

namespace tandem::chain {

class EmergencyController {
 public:
  EmergencyController(const control::Params& params, int uav_id);

  bool engaged() const { return engaged_step_.has_value(); }
  /// Starts from the given state: come smoothly to rest from its position and velocity (as the
  /// admittance does with zero force), hold there, then descend.
  void engage(const msg::PlantState& state);
  void disengage() { engaged_step_.reset(); }
  /// This UAV's allocation slice for the state's step (engage() first).
  msg::Allocation step(const msg::PlantState& state);
  /// The reference it tracks at a step (for tests and logs).
  msg::Reference reference(long long step) const;

 private:
  control::Params params_;
  int uav_id_;
  double dt_;
  PositionStage position_;
  AttitudeStage attitude_;
  AllocatorStage allocator_;
  std::optional<long long> engaged_step_;
  control::Vec3 start_m_ = control::Vec3::Zero();      // position when engaged
  control::Vec3 start_mps_ = control::Vec3::Zero();    // velocity when engaged
  control::Vec3 start_mps2_ = control::Vec3::Zero();   // acceleration when engaged
  control::Vec3 push_mps2_ = control::Vec3::Zero();    // attitude's minus measured acceleration when engaged
  control::Vec3 stop_time_constant_s_ = control::Vec3::Zero();
  control::Vec3 hold_m_ = control::Vec3::Zero();       // where the system comes to rest
  double ground_z_ = 0.0;
};

/// u = (1 - alpha) a + alpha b on the thrust and moments (bumpless hand-back).
msg::Allocation blend(const msg::Allocation& a, const msg::Allocation& b, double alpha);

}  // namespace tandem::chain
