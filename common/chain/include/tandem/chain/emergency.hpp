// An actuator agent's local emergency controller (docs/failsafe.md): when the chain above the
// agents (position controller, attitude controller or allocator) is lost, every agent runs the
// same control library on the plant state and the person's force — follow the person
// horizontally with the admittance's own model, hold the height, then descend at a bounded
// speed (a guided descent: the person still steers), land and idle the rotors — and applies
// only its own slice. The agents compute the same thing from the same inputs, so they stay
// consistent without talking to each other.
#pragma once

#include <algorithm>
#include <optional>

#include "tandem/chain/stages.hpp"

namespace tandem::chain {

/// A failsafe's descent after its hold (the agents' local controller, the position
/// controller's coast): at the bounded speed while nobody moves the vehicle; slower as the
/// horizontal reference speed (the person's push, followed) rises, paused above
/// kPauseSpeedMps — the person still steers, and the vehicle never touches down while it is
/// pushed sideways (a landing gear touching down sideways tips over).
class GuidedDescent {
 public:
  static constexpr double kPauseSpeedMps = 0.25;
  explicit GuidedDescent(double descent_speed_mps, double dt_s) : max_speed_mps_(descent_speed_mps), dt_s_(dt_s) {}
  void reset() { descended_m_ = speed_mps_ = 0.0; }
  /// One period of the descent at this horizontal reference speed.
  void advance(double horizontal_speed_mps) {
    speed_mps_ = max_speed_mps_ * std::clamp(1.0 - horizontal_speed_mps / kPauseSpeedMps, 0.0, 1.0);
    descended_m_ += speed_mps_ * dt_s_;
  }
  double descended_m() const { return descended_m_; }
  /// The descent's speed in the last period (>= 0).
  double speed_mps() const { return speed_mps_; }

 private:
  double max_speed_mps_, dt_s_;
  double descended_m_ = 0.0, speed_mps_ = 0.0;
};

class EmergencyController {
 public:
  EmergencyController(const control::Params& params, int uav_id);

  bool engaged() const { return engaged_step_.has_value(); }
  /// Starts from the given state: horizontally, the admittance from the measured position,
  /// velocity and acceleration, driven by the person's force from then on (with no force it
  /// comes smoothly to rest, as the admittance does); vertically, come to rest, hold, descend.
  void engage(const msg::PlantState& state);
  void disengage() { engaged_step_.reset(); }
  /// This UAV's allocation slice for the state's step (engage() first). `wrench`: the person's
  /// wrench of this step (nullptr: none — the force bridge is lost — which counts as no push).
  /// Calling it again for the same step gives the same slice.
  msg::Allocation step(const msg::PlantState& state, const msg::HumanWrench* wrench);
  /// The reference it tracks at a step; the horizontal part is the one of the last step()
  /// (for tests and logs).
  msg::Reference reference(long long step) const;

 private:
  control::Params params_;
  int uav_id_;
  double dt_;
  PositionStage position_;
  AttitudeStage attitude_;
  AllocatorStage allocator_;
  control::Admittance follow_;                       // the person's force -> the horizontal reference
  control::AdmittanceState follow_state_;
  long long follow_step_ = 0;                         // the step follow_state_ is at
  GuidedDescent descent_;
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
