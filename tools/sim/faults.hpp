// tandem-sim's faults: the one fault grammar (bus::FaultPlan, docs/fault-injection.md) turned
// into the in-process simulator's schedule (chain::FaultSchedule), with the bus's own
// per-sample decisions for the topic faults.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tandem/bus/faults.hpp"
#include "tandem/chain/simulate.hpp"
#include "tandem/chain/fault_schedule.hpp"
#include "tandem/control/params.hpp"

namespace tandem::sim {

/// Services the simulator can fault: force-bridge, admittance, position-ctrl, attitude-ctrl,
/// allocator, agent-1 .. agent-N. The plant is the simulator itself.
std::vector<std::string> faultable_services(int uav_count);

struct InProcessFaults {
  bus::FaultPlan plan;
  chain::FaultSchedule schedule;
  /// Keeps the compiled topic decisions alive for the schedule's callbacks.
  std::vector<std::shared_ptr<const bus::detail::TopicFaults>> compiled;
};

/// Builds the schedule; a restarted service is down for `restart_gap_s` of sim time. Throws
/// bus::FaultSpecError naming the spec for a service that does not exist.
InProcessFaults build_faults(const std::vector<std::string>& specs, const control::Params& params, double restart_gap_s,
                             std::uint64_t seed);

/// summary.json's `faults`: for each spec its kind and target, the requested and the effective
/// sim time (in process: the first step at or after T), the last step the faulted service
/// answered before it, the first failsafe transition at or after it and the latency from there.
nlohmann::json fault_records(const InProcessFaults& faults, const chain::SimulationRun& run, double dt_s);

}  // namespace tandem::sim
