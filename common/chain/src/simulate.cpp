#include "tandem/chain/simulate.hpp"

#include <cmath>

#include "tandem/chain/stages.hpp"

namespace tandem::chain {

long long scenario_steps(const control::Params& params, const control::Scenario& scenario) {
  return std::llround(scenario.duration_s * params.control.rate_hz);
}

FlightLog simulate(const control::Params& params, const control::Scenario& scenario,
                   const std::function<void(long long, long long)>& progress) {
  PlantStage plant(params, scenario);
  ForceBridgeStage bridge(params);
  AdmittanceStage admittance(params, scenario);
  PositionStage position(params);
  AttitudeStage attitude(params);
  AllocatorStage allocator(params);
  std::vector<AgentStage> agents;
  for (int i = 1; i <= allocator.uav_count(); ++i) agents.emplace_back(params, i);
  FlightLog log(params, scenario);

  const long long steps = scenario_steps(params, scenario);
  std::vector<msg::RotorCmd> commands(agents.size());
  for (long long k = 0; k < steps; ++k) {
    const msg::PlantState state = plant.state_message();
    const std::vector<msg::FtRaw> readings = plant.sensor_messages(state);
    const msg::HumanWrench wrench = bridge.step(readings, state);
    const msg::Reference reference = admittance.step(wrench);
    const msg::AttitudeSetpoint setpoint = position.step(reference, state);
    const msg::WrenchCmd wrench_cmd = attitude.step(setpoint, state);
    const std::vector<msg::Allocation> allocations = allocator.step(wrench_cmd);
    for (size_t i = 0; i < agents.size(); ++i) commands[i] = agents[i].step(allocations[i]);
    log.record({state, reference, setpoint, wrench_cmd, commands, plant.human_force()});
    plant.apply(commands);
    if (progress && k % 1000 == 0) progress(k, steps);
  }
  return log;
}

}  // namespace tandem::chain
