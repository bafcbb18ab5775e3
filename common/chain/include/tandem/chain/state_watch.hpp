// An actuator agent's watch of the plant state in realtime: lost once no state arrived for the
// stale time, counting only time in which the agent itself ran.
#pragma once

#include <chrono>
#include <optional>

namespace tandem::chain {

/// InputLiveness does the same on steps: an agent whose own watch did not run for more than
/// half the stale time (the kernel's real-time throttling stops every SCHED_FIFO thread of the
/// machine for up to 50 ms once they have used 95 % of a second; a SIGSTOP) could not have
/// received a state meanwhile, and the plant stood still too if the whole machine did. A new
/// window starts where it resumed, instead of declaring the plant lost on its own stall: on a
/// loaded 2-core machine the agents reported "no plant state for 50 ms" (and 101 ms) and
/// resumed a step later, in flights without any fault.
class StateWatch {
 public:
  using Clock = std::chrono::steady_clock;
  explicit StateWatch(Clock::duration stale_after) : stale_after_(stale_after) {}

  /// A state arrived at `t`.
  void saw(Clock::time_point t) {
    last_seen_ = t;
    seen_ = true;
    lost_ = false;
  }

  /// The watch, once per period: true once the state counts as lost at `now`, and from then on
  /// until a state arrives (a stall of the agent's own after the loss restarts nothing: the
  /// rotors' ramp-down goes on from since()).
  bool lost(Clock::time_point now) {
    if (!lost_ && last_check_ && now - *last_check_ > stale_after_ / 2 && last_seen_ < now) last_seen_ = now;
    last_check_ = now;
    lost_ = lost_ || (seen_ && now - last_seen_ > stale_after_);
    return lost_;
  }

  /// Since the newest state, or since this watch resumed from a stall of its own before the
  /// loss, whichever is later.
  Clock::duration since(Clock::time_point now) const { return now - last_seen_; }

 private:
  Clock::duration stale_after_;
  Clock::time_point last_seen_{};
  std::optional<Clock::time_point> last_check_;
  bool seen_ = false, lost_ = false;
};

}  // namespace tandem::chain
