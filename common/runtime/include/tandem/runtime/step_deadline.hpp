// The lockstep wait of a consumer for a step's input: the service's main thread sleeps until
// the pending step's input timeout runs out and then lets the service decide that step without
// the input (docs/failsafe.md).
//
// A new step does not wake the main thread: that was a thread hand-off per step and service
// (a futex wake, a context switch and a contended mutex on the data callback's critical path,
// measured in docs/benchmarks.md). Instead the main thread, while no step is pending, looks
// again every tenth of the timeout; a pending step's timeout is then honoured to within that
// tenth (200 ms -> at most 220 ms). Deadlines only move later (each step starts after the
// previous one), so a main thread sleeping towards an older deadline wakes early, never late.
#pragma once

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>

#include "tandem/runtime/hot_path.hpp"

namespace tandem::runtime {

class StepDeadline {
 public:
  explicit StepDeadline(double timeout_ms)
      : timeout_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double, std::milli>(timeout_ms))),
        idle_poll_(std::clamp<std::chrono::steady_clock::duration>(timeout_ / 10, std::chrono::milliseconds(1),
                                                                    std::chrono::milliseconds(100))),
        legacy_(legacy_hot_path()) {}

  /// A new step is pending from now on (call under the service's mutex).
  void start() {
    since_ = std::chrono::steady_clock::now();
    if (legacy_) wake_.notify_one();
  }

  /// Runs on the main thread with the service's mutex held by `lock`: while `waiting()`, calls
  /// `expired()` once the pending step's timeout has passed; returns when `stopped()`.
  template <class Stopped, class Waiting, class Expired>
  void run(std::unique_lock<std::mutex>& lock, Stopped stopped, Waiting waiting, Expired expired) {
    if (legacy_) return run_legacy(lock, stopped, waiting, expired);
    while (!stopped()) {
      const auto now = std::chrono::steady_clock::now();
      if (!waiting()) {
        wake_.wait_until(lock, now + idle_poll_);
      } else if (now >= since_ + timeout_) {
        expired();
      } else {
        // Woken at the deadline of the step pending now; a later step moves it (re-checked).
        wake_.wait_until(lock, std::min(since_ + timeout_, now + std::chrono::milliseconds(100)));
      }
    }
  }

  std::chrono::steady_clock::duration idle_poll() const { return idle_poll_; }

 private:
  template <class Stopped, class Waiting, class Expired>
  void run_legacy(std::unique_lock<std::mutex>& lock, Stopped stopped, Waiting waiting, Expired expired) {
    while (!stopped()) {
      if (!waiting()) {
        wake_.wait_for(lock, std::chrono::milliseconds(100));
      } else if (wake_.wait_until(lock, since_ + timeout_) == std::cv_status::timeout) {
        expired();
      }
    }
  }

  std::chrono::steady_clock::duration timeout_;
  std::chrono::steady_clock::duration idle_poll_;
  bool legacy_;
  std::chrono::steady_clock::time_point since_{};
  std::condition_variable wake_;
};

}  // namespace tandem::runtime
