// The whole chain in one process: the same stages and the same failsafes (chain/failsafe.hpp),
// called in the same order on the same messages as the distributed system (plant -> force
// bridge -> admittance -> position -> attitude -> allocator -> agents -> plant), optionally
// with faults (chain/fault_schedule.hpp) that silence services or drop, corrupt or delay a
// topic's samples.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "tandem/chain/fault_schedule.hpp"
#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/flight_log.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/scenario.hpp"

namespace tandem::chain {

/// Number of control steps of a scenario: round(duration * rate).
long long scenario_steps(const control::Params& params, const control::Scenario& scenario);

struct SimulationOptions {
  /// Realtime semantics: the failsafes' realtime thresholds (stale_after_periods(true)), the
  /// consumers take the newest sample instead of waiting for their step's, and a delayed
  /// sample arrives ceil(delay / period) steps late. Lockstep: a consumer waits for its step's
  /// input, so a delay shorter than lockstep_input_timeout_ms costs no sim time and a longer one
  /// makes the sample one step late.
  bool realtime = false;
  /// The deployment's lockstep wait (config::Deployment, control.failsafe.
  /// lockstep_input_timeout_ms), for the delay model; the default is the deployment's
  /// (chain_closed_loop_test, SimulationOptions.*, checks that they agree).
  double lockstep_input_timeout_ms = 200.0;
  const FaultSchedule* faults = nullptr;
  /// `progress(step, total)`, if given, is called every 1000 steps.
  std::function<void(long long, long long)> progress;
};

struct FailsafeEvent {
  std::string service;
  Transition transition;
};

struct SimulationRun {
  FlightLog log;
  std::vector<FailsafeEvent> events;
  /// Samples each service rejected (corrupted on the way), by service.
  std::map<std::string, long long> rejected;
  /// The last step each service published its output for (-1: never).
  std::map<std::string, long long> last_answered_step;
};

SimulationRun simulate(const control::Params& params, const control::Scenario& scenario,
                       const SimulationOptions& options);

/// Fault-free lockstep run.
FlightLog simulate(const control::Params& params, const control::Scenario& scenario,
                   const std::function<void(long long, long long)>& progress = {});

}  // namespace tandem::chain
