// The whole chain in one process: the same stages, called in the same order on the same
// messages as the distributed system (plant -> force bridge -> admittance -> position ->
// attitude -> allocator -> agents -> plant).
#pragma once

#include <functional>

#include "tandem/chain/flight_log.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/scenario.hpp"

namespace tandem::chain {

/// Number of control steps of a scenario: round(duration * rate).
long long scenario_steps(const control::Params& params, const control::Scenario& scenario);

/// Runs the scenario. `progress(step, total)`, if given, is called every 1000 steps.
FlightLog simulate(const control::Params& params, const control::Scenario& scenario,
                   const std::function<void(long long, long long)>& progress = {});

}  // namespace tandem::chain
