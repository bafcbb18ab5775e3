// The lockstep wait of a consumer for a step's input: the service's main thread sleeps until
// the pending step's input timeout runs out, woken early whenever a new step begins, and then
// lets the service decide that step without the input (docs/failsafe.md).
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

namespace tandem::runtime {

class StepDeadline {
 public:
  explicit StepDeadline(double timeout_ms)
      : timeout_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double, std::milli>(timeout_ms))) {}

  /// A new step is pending from now on (call under the service's mutex).
  void start() {
    since_ = std::chrono::steady_clock::now();
    wake_.notify_one();
  }

  /// Runs on the main thread with the service's mutex held by `lock`: while `waiting()`, calls
  /// `expired()` once the pending step's timeout has passed; returns when `stopped()`.
  template <class Stopped, class Waiting, class Expired>
  void run(std::unique_lock<std::mutex>& lock, Stopped stopped, Waiting waiting, Expired expired) {
    while (!stopped()) {
      if (!waiting()) {
        wake_.wait_for(lock, std::chrono::milliseconds(100));
      } else if (wake_.wait_until(lock, since_ + timeout_) == std::cv_status::timeout) {
        expired();
      }
    }
  }

 private:
  std::chrono::steady_clock::duration timeout_;
  std::chrono::steady_clock::time_point since_{};
  std::condition_variable wake_;
};

}  // namespace tandem::runtime
