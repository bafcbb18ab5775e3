// Freshness of one input: how old it is (in control periods) and whether it is lost.
//
// One rule for every consumer (docs/failsafe.md): at step k an input is fresh if its newest
// sample belongs to a step no older than k - tolerance (0 in lockstep, where the step's own
// sample is expected; 1 in realtime, where the newest sample may still be from the previous
// period); it is lost once it is `stale_after` periods old, and handed back only after
// `fresh_to_recover` consecutive fresh steps.
#pragma once

#include <optional>
#include <string>

namespace tandem::chain {

struct LivenessTransition {
  bool now_live = false;
  std::string reason;
};

class InputLiveness {
 public:
  InputLiveness(int stale_after, int fresh_to_recover, int tolerance)
      : stale_after_(stale_after), fresh_to_recover_(fresh_to_recover), tolerance_(tolerance) {}

  /// Records the step of a sample as it arrives.
  void saw(long long step) {
    if (!newest_ || step > *newest_) newest_ = step;
  }
  std::optional<long long> newest() const { return newest_; }

  /// Age of the input at step k, in periods (k + 1 if it was never seen), counted from a gap
  /// in the consumer's own clock at the latest (see evaluate()).
  long long age(long long k) const {
    if (!newest_) return k + 1;
    return k - (origin_ && *origin_ > *newest_ ? *origin_ : *newest_);
  }
  bool fresh(long long k) const { return newest_ && k - *newest_ <= tolerance_; }

  /// Evaluates step k (call once per step, in order); returns a transition if the input was
  /// just lost or just handed back.
  std::optional<LivenessTransition> evaluate(long long k) {
    // A jump of more than stale_after steps in the consumer's own clock means that it (or its
    // clock input) did not run meanwhile — a SIGSTOP, a stalled host: its inputs' samples of
    // the gap may still be on their way, so every input gets stale_after periods from the gap
    // before it counts as lost, instead of being declared lost by the consumer's own stall.
    if (last_evaluated_ && k - *last_evaluated_ > stale_after_) origin_ = k - 1;
    last_evaluated_ = k;
    if (fresh(k)) {
      ever_fresh_ = true;
      if (!live_ && ++fresh_run_ >= fresh_to_recover_) {
        live_ = true;
        fresh_run_ = 0;
        return LivenessTransition{true, std::to_string(fresh_to_recover_) + " consecutive fresh samples"};
      }
      return std::nullopt;
    }
    fresh_run_ = 0;
    if (live_ && ever_fresh_ && age(k) >= stale_after_) {
      live_ = false;
      return LivenessTransition{false, "no sample for " + std::to_string(age(k)) + " periods"};
    }
    return std::nullopt;
  }

  /// Live until lost; a consumer starts assuming its inputs are live.
  bool live() const { return live_; }
  /// True once the input was fresh: only then may a consumer stop waiting for it (the first
  /// samples after start-up may take long; there is nothing to lose before them).
  bool established() const { return ever_fresh_; }

 private:
  int stale_after_;
  int fresh_to_recover_;
  int tolerance_;
  std::optional<long long> newest_;
  std::optional<long long> last_evaluated_, origin_;
  bool live_ = true;
  bool ever_fresh_ = false;
  int fresh_run_ = 0;
};

}  // namespace tandem::chain
