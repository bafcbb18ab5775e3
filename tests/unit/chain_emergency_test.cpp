// The agents' local emergency controller, in process: the chain above the agents is cut off
// during a hover; every agent's own controller holds, descends at the configured speed, lands
// softly and idles the rotors; the agents' commands agree with each other.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tandem/chain/emergency.hpp"
#include "tandem/chain/flight_log.hpp"

using namespace tandem;

TEST(EmergencyController, HoldsThenDescendsAndLandsSoftly) {
  const control::Params params;
  control::Scenario s;
  s.name = "emergency";
  s.duration_s = 30.0;
  s.takeoff = {1.5, 4.0};
  s.forces.push_back({6.0, 3.0, control::Vec3(4.0, 0.0, 0.0)});   // moving when the chain is lost
  chain::PlantStage plant(params, s);
  chain::ForceBridgeStage bridge(params);
  chain::AdmittanceStage admittance(params, s);
  chain::PositionStage position(params);
  chain::AttitudeStage attitude(params);
  chain::AllocatorStage allocator(params);
  chain::AgentStage agent1(params, 1), agent2(params, 2);
  chain::EmergencyController local1(params, 1), local2(params, 2);
  chain::FlightLog log(params, s);

  const long long cut = 8000;   // the chain is lost at t = 8 s
  double hold_z = 0.0, worst_hold_error = 0.0, fastest_descent = 0.0, speed_at_cut = 0.0;
  double fastest_tilt_rate_before = 0.0, fastest_tilt_rate_after = 0.0;
  for (long long k = 0; k < 30000; ++k) {
    const msg::PlantState state = plant.state_message();
    const auto readings = plant.sensor_messages(state);
    const msg::Reference ref = admittance.step(bridge.step(readings, state));
    const msg::AttitudeSetpoint sp = position.step(ref, state);
    const msg::WrenchCmd w = attitude.step(sp, state);
    std::vector<msg::RotorCmd> cmds;
    const double tilt_rate = std::hypot(state.body_rate_radps[0], state.body_rate_radps[1]);
    if (k < cut) {
      fastest_tilt_rate_before = std::max(fastest_tilt_rate_before, tilt_rate);
    } else if (k < cut + 500) {   // the take-over (the push ends at 9 s, a step release)
      fastest_tilt_rate_after = std::max(fastest_tilt_rate_after, tilt_rate);
    }
    if (k < cut) {
      const auto alloc = allocator.step(w);
      cmds = {agent1.step(alloc[0]), agent2.step(alloc[1])};
    } else {
      if (k == cut) {
        local1.engage(state);
        local2.engage(state);
        hold_z = state.position_m[2];
        speed_at_cut = state.velocity_mps[0];
      }
      const msg::Allocation a1 = local1.step(state);
      const msg::Allocation a2 = local2.step(state);
      cmds = {agent1.step(a1), agent2.step(a2)};
      if (k < cut + 2000) worst_hold_error = std::max(worst_hold_error, std::abs(state.position_m[2] - hold_z));
      if (!state.on_ground) fastest_descent = std::max(fastest_descent, -state.velocity_mps[2]);
    }
    log.record({state, ref, sp, w, cmds, plant.human_force()});
    plant.apply(cmds);
  }
  EXPECT_NEAR(hold_z, 1.5, 0.01);
  EXPECT_GT(speed_at_cut, 1.0) << "the test should cut the chain while the system moves";
  // Taking over in mid-push is smooth: the local controller starts at the vehicle's attitude
  // (not at the measured acceleration, which includes the push), so the roll/pitch rate stays
  // of the order of the push's own and of the command's rate limit, far below the
  // loss-of-control watchdog.
  EXPECT_GT(fastest_tilt_rate_before, 0.1) << "the push should tilt the vehicle";
  EXPECT_LT(fastest_tilt_rate_after, 0.6 * params.control.failsafe.watchdog_max_body_rate_radps)
      << "before the cut: " << fastest_tilt_rate_before;
  EXPECT_LT(log.summary().max_tilt_deg, 30.0);
  EXPECT_LT(worst_hold_error, 0.02) << "the local controller should hold where it took over";
  EXPECT_LE(fastest_descent, 0.5);
  ASSERT_TRUE(log.summary().touchdown_speed_mps.has_value());
  EXPECT_LT(*log.summary().touchdown_speed_mps, 0.5);
  EXPECT_FALSE(log.summary().crashed);
  EXPECT_TRUE(plant.rigid_state().on_ground);
  // Landed: the rotors idle.
  const msg::PlantState last = plant.state_message();
  const auto idle = agent1.step(local1.step(last));
  for (double w : idle.rotor_speed_radps) EXPECT_EQ(w, params.controller_model.rotor.speed_min_radps);
}

TEST(EmergencyController, AgentsComputeTheSameFromTheSameState) {
  const control::Params params;
  chain::EmergencyController a(params, 1), b(params, 2);
  chain::AllocatorStage allocator(params);
  msg::PlantState s;
  s.header.step = 100;
  s.position_m = {1.0, -2.0, 1.4};
  s.attitude_rad = {0.02, -0.01, 0.0};
  s.on_ground = false;
  a.engage(s);
  b.engage(s);
  // Each agent's slice is its part of one and the same allocation.
  const msg::Allocation sa = a.step(s);
  const msg::Allocation sb = b.step(s);
  EXPECT_EQ(sa.uav_id, 1);
  EXPECT_EQ(sb.uav_id, 2);
  EXPECT_NEAR(sa.thrust_n + sb.thrust_n, params.controller_model.total_mass_kg() * 9.81, 2.0);
}
