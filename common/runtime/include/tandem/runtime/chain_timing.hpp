// The realtime plant's account of the chain's timing: how long after a state went out the last
// of the n agents' commands answering it arrived (state -> rotor_cmd, the chain's whole path),
// and how each step's commands came (on time, late, missing). Not thread-safe: the plant calls
// it under its own lock, from the bus's callbacks and from its clock.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "tandem/runtime/periodic_clock.hpp"
#include "tandem/runtime/timing.hpp"

namespace tandem::runtime {

class ChainTiming {
 public:
  /// Steps whose answers may still be in flight: a command older than this is not matched.
  static constexpr std::size_t kStepsInFlight = 4096;

  explicit ChainTiming(int uav_count) : uav_count_(uav_count), published_ns_(kStepsInFlight, 0), arrivals_(kStepsInFlight, 0) {}

  /// The state of `step` went out at `now_ns`.
  void state_published(long long step, int64_t now_ns) {
    const std::size_t slot = slot_of(step);
    arrivals_[slot] = 0;
    published_ns_[slot] = now_ns;
  }
  /// One agent's command answering the state of `step` arrived at `now_ns`; the last of the
  /// n gives the step's latency.
  void command_arrived(long long step, int64_t now_ns) {
    const std::size_t slot = slot_of(step);
    if (++arrivals_[slot] == uav_count_) latencies_ns_.push_back(now_ns - published_ns_[slot]);
  }
  /// A step was flown with `late` commands that answered an older state and `missing` UAVs
  /// that had none yet; either makes it a missed deadline.
  void step_decided(int late, int missing) {
    late_commands_ += static_cast<uint64_t>(late);
    missing_commands_ += static_cast<uint64_t>(missing);
    if (late + missing > 0) ++deadline_misses_;
  }

  uint64_t deadline_misses() const { return deadline_misses_; }
  uint64_t late_commands() const { return late_commands_; }
  uint64_t missing_commands() const { return missing_commands_; }
  LatencySummary latency() const { return summarize_latencies(latencies_ns_); }

  /// summary.json's `timing` of a realtime flight: the latency, the tallies, and the clock's
  /// overruns and stalls (none without a clock).
  nlohmann::json to_json(const PeriodicClock* clock, double rate_hz) const;

 private:
  static std::size_t slot_of(long long step) { return static_cast<std::size_t>(step) % kStepsInFlight; }

  int uav_count_;
  std::vector<int64_t> published_ns_;
  std::vector<int> arrivals_;
  std::vector<int64_t> latencies_ns_;
  uint64_t deadline_misses_ = 0, late_commands_ = 0, missing_commands_ = 0;
};

}  // namespace tandem::runtime
