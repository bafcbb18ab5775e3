// The realtime plant's clock: one tick per control period on CLOCK_MONOTONIC, absolute
// deadlines (no drift), and a record of the stalls.
//
// Far behind (the process was stopped or starved), the world does not catch up in a burst of
// steps nobody could answer: the clock resumes from now. Each such overrun is kept (the step it
// resumed at and how far behind it was, the first kStallsKept), so that the flight record tells
// a stall of the plant from a lost delivery: both look like a lost input to every reader.
#pragma once

#include <time.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tandem::runtime {

class PeriodicClock {
 public:
  struct Stall {
    long long step;
    int64_t behind_ns;
  };
  static constexpr std::size_t kStallsKept = 100;
  /// Resume from now when more than this many periods behind.
  static constexpr int kMaxPeriodsBehind = 10;

  explicit PeriodicClock(int64_t period_ns) : period_ns_(period_ns) { clock_gettime(CLOCK_MONOTONIC, &next_); }

  /// Sleeps until the deadline of `step` (the one after the previous call's).
  void wait_for_step(long long step) {
    next_.tv_nsec += period_ns_;
    while (next_.tv_nsec >= 1'000'000'000) {
      next_.tv_nsec -= 1'000'000'000;
      ++next_.tv_sec;
    }
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    const int64_t behind_ns = (now.tv_sec - next_.tv_sec) * 1'000'000'000LL + (now.tv_nsec - next_.tv_nsec);
    if (behind_ns > kMaxPeriodsBehind * period_ns_) {
      next_ = now;
      ++overruns_;
      if (stalls_.size() < kStallsKept) stalls_.push_back({step, behind_ns});
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next_, nullptr);
  }

  /// Times the clock was more than kMaxPeriodsBehind periods behind and resumed from now.
  uint64_t overruns() const { return overruns_; }
  const std::vector<Stall>& stalls() const { return stalls_; }

 private:
  int64_t period_ns_;
  timespec next_{};
  uint64_t overruns_ = 0;
  std::vector<Stall> stalls_;
};

}  // namespace tandem::runtime
