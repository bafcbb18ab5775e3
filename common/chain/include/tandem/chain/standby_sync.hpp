// Whether a lockstep backup's stage is in step with its primary's (docs/failsafe.md, "Hot
// standby"). A consumer takes a backup's sample whenever the primary's is not there first (a
// reader that matched the backup's writer before the primary's, a primary whose participant
// lease ran out while it was starved of CPU), so a backup may publish only what the primary
// would have: the output of a stage whose state is the primary's. That holds from a backup's
// first step 0, from a step before which it took over the primary's whole state after the step
// before, and after every step that directly follows one that held; a missed step (the state of
// step k - 1 never came, it started late) breaks it until the next take-over.
#pragma once

namespace tandem::chain {

class StandbySync {
 public:
  /// Before the stage computes step `step`; `restored`: it has just taken over the primary's
  /// state after step - 1. True when the output of this step is the primary's.
  bool before_step(long long step, bool restored) {
    in_step_ = restored || (last_step_ < 0 ? step == 0 : in_step_ && step == last_step_ + 1);
    last_step_ = step;
    if (!in_step_) ++withheld_;
    return in_step_;
  }
  /// Whether the last step was in step.
  bool in_step() const { return in_step_; }
  /// How many steps were computed out of step (their outputs withheld).
  unsigned long long withheld() const { return withheld_; }

 private:
  long long last_step_ = -1;
  bool in_step_ = false;
  unsigned long long withheld_ = 0;
};

}  // namespace tandem::chain
