// StepDeadline: a pending step is decided without its input only after its timeout, a new step
// moves the deadline, and a step that completes in time is never expired. Only lower bounds on
// time are asserted (a sleep never ends early); upper bounds are generous, for a loaded machine.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/timing.hpp"

using namespace std::chrono;
using tandem::runtime::StepDeadline;

namespace {

struct Harness {
  explicit Harness(double timeout_ms) : deadline(timeout_ms) {
    main = std::thread([this] {
      std::unique_lock lock(mutex);
      deadline.run(
          lock, [this] { return stop; }, [this] { return pending > done; },
          [this] {
            expired_at.push_back(steady_clock::now());
            expired_step.push_back(pending);
            done = pending;   // decided without its input
          });
    });
  }
  ~Harness() {
    {
      std::lock_guard lock(mutex);
      stop = true;
    }
    main.join();
  }
  steady_clock::time_point begin_step() {
    std::lock_guard lock(mutex);
    ++pending;
    deadline.start();
    return steady_clock::now();
  }
  /// False if the step had already been expired (the test thread was held up that long).
  bool complete_step() {
    std::lock_guard lock(mutex);
    const bool in_time = done < pending;
    done = pending;
    return in_time;
  }
  void begin_and_complete_step() {
    std::lock_guard lock(mutex);
    ++pending;
    deadline.start();
    done = pending;
  }
  std::size_t expirations() {
    std::lock_guard lock(mutex);
    return expired_at.size();
  }
  bool wait_expirations(std::size_t n, milliseconds limit) {
    const auto end = steady_clock::now() + limit;
    while (expirations() < n) {
      if (steady_clock::now() > end) return false;
      std::this_thread::sleep_for(milliseconds(1));
    }
    return true;
  }

  std::mutex mutex;
  StepDeadline deadline;
  bool stop = false;
  long pending = 0, done = 0;
  std::vector<steady_clock::time_point> expired_at;
  std::vector<long> expired_step;
  std::thread main;
};

}  // namespace

TEST(StepDeadline, ExpiresAPendingStepOnlyAfterItsTimeout) {
  Harness h(50.0);
  std::this_thread::sleep_for(milliseconds(20));   // the main thread is idle first
  const auto started = h.begin_step();
  ASSERT_TRUE(h.wait_expirations(1, seconds(10)));
  std::lock_guard lock(h.mutex);
  EXPECT_GE(h.expired_at[0] - started, milliseconds(50));
  EXPECT_EQ(h.done, 1);
}

TEST(StepDeadline, ANewStepMovesTheDeadline) {
  Harness h(300.0);
  h.begin_step();
  std::this_thread::sleep_for(milliseconds(100));
  if (!h.complete_step()) GTEST_SKIP() << "the machine held this thread up past the first deadline";
  const auto second = h.begin_step();   // before the first step's deadline
  ASSERT_TRUE(h.wait_expirations(1, seconds(10)));
  std::lock_guard lock(h.mutex);
  // The only expiry is the second step's, and not before its own full timeout: the first
  // step's deadline (200 ms earlier) did not decide it.
  ASSERT_EQ(h.expired_step.size(), 1u);
  EXPECT_EQ(h.expired_step[0], 2);
  EXPECT_GE(h.expired_at[0] - second, milliseconds(300));
}

TEST(StepDeadline, AStepCompletedInTimeIsNeverExpired) {
  Harness h(30.0);
  for (int i = 0; i < 20; ++i) {
    h.begin_and_complete_step();
    std::this_thread::sleep_for(milliseconds(2));
  }
  std::this_thread::sleep_for(milliseconds(100));   // past every deadline
  EXPECT_EQ(h.expirations(), 0u);
}

TEST(StepDeadline, IdlePollIsATenthOfTheTimeoutWithinBounds) {
  EXPECT_EQ(StepDeadline(200.0).idle_poll(), milliseconds(20));
  EXPECT_EQ(StepDeadline(5.0).idle_poll(), milliseconds(1));
  EXPECT_EQ(StepDeadline(5000.0).idle_poll(), milliseconds(100));
}

TEST(LatencySummary, PercentilesAreTheCdf) {
  std::vector<int64_t> ns;
  for (int i = 1; i <= 1000; ++i) ns.push_back(i * 1000);   // 1..1000 us
  const auto s = tandem::runtime::summarize_latencies(ns);
  ASSERT_EQ(s.percentiles_us.size(), 101u);
  EXPECT_DOUBLE_EQ(s.percentiles_us.front(), 1.0);
  EXPECT_DOUBLE_EQ(s.percentiles_us.back(), 1000.0);
  EXPECT_DOUBLE_EQ(s.percentiles_us[50], s.p50_us);
  EXPECT_DOUBLE_EQ(s.percentiles_us[99], s.p99_us);
  for (std::size_t i = 1; i < s.percentiles_us.size(); ++i) EXPECT_LE(s.percentiles_us[i - 1], s.percentiles_us[i]);
  EXPECT_TRUE(tandem::runtime::summarize_latencies({}).percentiles_us.empty());
}
