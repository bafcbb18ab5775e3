// Real-time scheduling of a service process (config/scheduling.yaml, docs/realtime.md):
// SCHED_FIFO at the service's priority, locked and prefaulted memory, CPU affinity. Applied on
// the main thread before the DDS participant exists, so that every thread the middleware
// creates afterwards (both vendors create theirs with inherited scheduling) runs with the
// service's policy and priority, and its stack is locked and small.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "tandem/config/config.hpp"

namespace tandem::runtime {

/// What one service asks for: the plan's entry for its kind with the command line's overrides.
struct SchedulingRequest {
  bool fifo = false;             // false: the normal scheduler
  int priority = 0;              // SCHED_FIFO 1..98 when fifo
  bool lock_memory = false;
  std::size_t prefault_heap_bytes = 0;
  std::size_t thread_stack_bytes = 0;
  std::vector<int> cpus;         // empty: any
};

/// The request of service `kind`: priority 0 in the plan (or --sched-policy other) means the
/// normal scheduler. Throws std::invalid_argument naming the option for a priority outside 1..98.
SchedulingRequest scheduling_request(const config::SchedulingConfig& plan, const std::string& kind,
                                     const std::optional<std::string>& policy_override,
                                     const std::optional<int>& priority_override,
                                     const std::optional<std::vector<int>>& cpus_override);

/// What the kernel says the calling thread got, and why it is less than asked for.
struct SchedulingOutcome {
  std::string policy;            // "SCHED_FIFO", "SCHED_OTHER", ... (read back)
  int priority = 0;              // read back
  bool memory_locked = false;
  std::vector<int> cpus;         // the affinity read back
  std::vector<std::string> warnings;   // one line each: what was refused and what would allow it
  std::string describe() const;
};

/// Applies `request` to the calling thread and process. What the system refuses (no
/// CAP_SYS_NICE, an rtprio or memlock limit, a container) becomes a warning and a normal run;
/// a CPU that does not exist is an error (std::invalid_argument naming it).
SchedulingOutcome apply_scheduling(const SchedulingRequest& request);

/// The policy's name as the kernel's constant: "SCHED_FIFO" for SCHED_FIFO.
std::string policy_name(int policy);

}  // namespace tandem::runtime
