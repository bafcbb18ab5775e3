// What the plant knows of the other services from their heartbeats (tandem/heartbeat, every
// 100 ms): each one's state, when it was last heard, and how many input samples it rejected.
// The plant starts once every expected service is ready, and in lockstep keeps waiting for an
// agent that is still running. Not thread-safe: the plant calls it under its own lock.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "tandem/msg/enums.hpp"

namespace tandem::runtime {

/// The services the plant waits for: `default` (the chain's five and the n agents), `none`, or
/// a comma list; the recorder named by `recorder` (TANDEM_RECORDER, may be empty) is added, so
/// that a recording holds the first samples.
std::vector<std::string> expected_services(const std::string& spec, int uav_count, const std::string& recorder);

class ServiceRoster {
 public:
  using Clock = std::chrono::steady_clock;

  void heard(const std::string& service, uint8_t state, uint64_t samples_rejected, Clock::time_point now) {
    entries_[service] = {state, now, samples_rejected};
  }
  /// Every one of `names` said it is ready (or running).
  bool all_ready(const std::vector<std::string>& names) const;
  /// Those of `names` not heard from at all, comma-separated.
  std::string unheard(const std::vector<std::string>& names) const;
  /// `service` was heard within `within` of `now`.
  bool alive(const std::string& service, Clock::time_point now, Clock::duration within) const {
    const auto it = entries_.find(service);
    return it != entries_.end() && now - it->second.last_heard < within;
  }
  /// The samples each service reported rejected in its last heartbeat.
  std::map<std::string, uint64_t> samples_rejected() const;

 private:
  struct Entry {
    uint8_t state;
    Clock::time_point last_heard;
    uint64_t samples_rejected;
  };
  std::map<std::string, Entry> entries_;
};

/// The file the runner reads sim time from to fire process faults (TANDEM_SIM_CLOCK_FILE,
/// docs/runner.md): replaced atomically every 20 steps; nothing without a path.
class SimClockFile {
 public:
  explicit SimClockFile(std::string path) : path_(std::move(path)) {}
  /// The file at TANDEM_SIM_CLOCK_FILE, if set.
  static SimClockFile from_environment();
  /// Step `next_step` is next: its sim time, at `dt_s` per step.
  void publish(long long next_step, double dt_s) const;

 private:
  std::string path_;
};

}  // namespace tandem::runtime
