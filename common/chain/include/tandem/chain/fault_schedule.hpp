// Faults for the in-process simulator, in steps: which service is down when, and what happens
// to a topic's samples. Plain data plus one decision callback per faulted topic, so that the
// chain stays free of the bus: tandem-sim builds a schedule from the one fault grammar
// (bus::FaultPlan) and the bus's own per-sample decision (docs/fault-injection.md), and
// chain::simulate flies it with the failsafes of chain/failsafe.hpp.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace tandem::chain {

inline constexpr long long kNeverStep = std::numeric_limits<long long>::max();

/// A service that does not run over [from_step, until_step): killed (until never), stopped
/// (then it goes on with the state it had) or restarted (then a new instance starts from the
/// state the plant kept, as the runner's restart does).
struct ServiceOutage {
  std::string service;               // force-bridge, admittance, position-ctrl, attitude-ctrl, allocator, agent-K
  long long from_step = 0;
  long long until_step = kNeverStep;
  bool new_instance = false;         // comes back as a restarted process
  std::string spec;                  // the fault as written
};

/// What happens to one sample on its way to a reader (in the order of the bus: drop, corrupt,
/// delay).
struct SampleFate {
  bool dropped = false;
  bool corrupted = false;            // the reader rejects it (counted)
  double delay_ms = 0.0;
};

/// The faults of one topic: `fate(step, seq, key)` for a sample of that step, its writer's seq
/// and, on a keyed topic, its key (uav_id); -1 for none.
struct TopicFault {
  std::string topic;                 // full name, "tandem/allocation"
  std::function<SampleFate(long long step, std::uint64_t seq, long long key)> fate;
  std::vector<std::string> specs;
};

struct FaultSchedule {
  std::vector<ServiceOutage> outages;
  std::vector<TopicFault> topics;
  bool empty() const { return outages.empty() && topics.empty(); }
};

}  // namespace tandem::chain
