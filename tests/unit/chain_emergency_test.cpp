// The agents' local emergency controller, in process: the chain above the agents is cut off
// during a push; every agent's own controller follows the person horizontally (the path the
// admittance gives for the same force), holds the height, descends at the configured speed,
// lands softly and idles the rotors; without the person's wrench it comes to rest; the agents'
// commands agree with each other.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tandem/chain/emergency.hpp"
#include "tandem/chain/flight_log.hpp"

using namespace tandem;

namespace {
struct CutFlight {
  double hold_z = 0.0, worst_hold_error = 0.0, fastest_descent = 0.0, speed_at_cut = 0.0;
  double fastest_tilt_rate_before = 0.0, fastest_tilt_rate_after = 0.0;
  double worst_path_distance = 0.0;   // horizontally from the admittance's path, airborne
  double x_at_cut = 0.0, x_end_of_hold = 0.0;
};

control::Scenario cut_scenario() {
  control::Scenario s;
  s.name = "emergency";
  s.duration_s = 30.0;
  s.takeoff = {1.5, 4.0};
  s.forces.push_back({6.0, 3.0, control::Vec3(4.0, 0.0, 0.0)});   // moving when the chain is lost
  return s;
}

// The chain flies until 8 s (a 4 N push along x from 6 s to 9 s), then each agent's local
// controller, with (follow) or without the person's wrench.
CutFlight fly_with_cut(bool follow, chain::FlightLog& log, msg::PlantState& last, msg::HumanWrench& last_wrench,
                       chain::EmergencyController& local1) {
  const control::Params params;
  const control::Scenario s = cut_scenario();
  chain::PlantStage plant(params, s);
  chain::ForceBridgeStage bridge(params);
  chain::AdmittanceStage admittance(params, s);
  chain::PositionStage position(params);
  chain::AttitudeStage attitude(params);
  chain::AllocatorStage allocator(params);
  chain::AgentStage agent1(params, 1), agent2(params, 2);
  chain::EmergencyController local2(params, 2);
  CutFlight f;

  const long long cut = 8000;   // the chain is lost at t = 8 s
  for (long long k = 0; k < 30000; ++k) {
    const msg::PlantState state = plant.state_message();
    const auto readings = plant.sensor_messages(state);
    const msg::HumanWrench wrench = bridge.step(readings, state);
    // The admittance keeps running: the path the person guides (state.control_mode stays 0
    // here, so it does not re-anchor to the vehicle).
    const msg::Reference ref = admittance.step(wrench);
    const msg::AttitudeSetpoint sp = position.step(ref, state);
    const msg::WrenchCmd w = attitude.step(sp, state);
    std::vector<msg::RotorCmd> cmds;
    const double tilt_rate = std::hypot(state.body_rate_radps[0], state.body_rate_radps[1]);
    if (k < cut) {
      f.fastest_tilt_rate_before = std::max(f.fastest_tilt_rate_before, tilt_rate);
    } else if (k < cut + 500) {   // the take-over (the push ends at 9 s, a step release)
      f.fastest_tilt_rate_after = std::max(f.fastest_tilt_rate_after, tilt_rate);
    }
    if (k < cut) {
      const auto alloc = allocator.step(w);
      cmds = {agent1.step(alloc[0]), agent2.step(alloc[1])};
    } else {
      if (k == cut) {
        local1.engage(state);
        local2.engage(state);
        f.hold_z = state.position_m[2];
        f.speed_at_cut = state.velocity_mps[0];
        f.x_at_cut = state.position_m[0];
      }
      const msg::HumanWrench* followed = follow ? &wrench : nullptr;
      const msg::Allocation a1 = local1.step(state, followed);
      const msg::Allocation a2 = local2.step(state, followed);
      cmds = {agent1.step(a1), agent2.step(a2)};
      if (k < cut + 2000) f.worst_hold_error = std::max(f.worst_hold_error, std::abs(state.position_m[2] - f.hold_z));
      if (k == cut + 2000) f.x_end_of_hold = state.position_m[0];
      if (!state.on_ground) f.fastest_descent = std::max(f.fastest_descent, -state.velocity_mps[2]);
      if (state.position_m[2] > 0.05) {
        f.worst_path_distance = std::max(f.worst_path_distance, std::hypot(state.position_m[0] - ref.position_m[0],
                                                                           state.position_m[1] - ref.position_m[1]));
      }
    }
    log.record({state, ref, sp, w, cmds, plant.human_force()});
    plant.apply(cmds);
    last_wrench = wrench;
  }
  last = plant.state_message();
  EXPECT_TRUE(plant.rigid_state().on_ground);
  return f;
}

void expect_safe_landing(const CutFlight& f, const chain::FlightLog& log, const control::Params& params) {
  EXPECT_NEAR(f.hold_z, 1.5, 0.01);
  EXPECT_GT(f.speed_at_cut, 1.0) << "the test should cut the chain while the system moves";
  // Taking over in mid-push is smooth: the local controller starts at the vehicle's attitude
  // (not at the measured acceleration, which includes the push), so the roll/pitch rate stays
  // of the order of the push's own and of the command's rate limit, far below the
  // loss-of-control watchdog.
  EXPECT_GT(f.fastest_tilt_rate_before, 0.1) << "the push should tilt the vehicle";
  EXPECT_LT(f.fastest_tilt_rate_after, 0.6 * params.control.failsafe.watchdog_max_body_rate_radps)
      << "before the cut: " << f.fastest_tilt_rate_before;
  EXPECT_LT(log.summary().max_tilt_deg, 30.0);
  EXPECT_LT(f.worst_hold_error, 0.02) << "the local controller should hold the height where it took over";
  EXPECT_LE(f.fastest_descent, 0.5);
  ASSERT_TRUE(log.summary().touchdown_speed_mps.has_value());
  EXPECT_LT(*log.summary().touchdown_speed_mps, 0.5);
  EXPECT_FALSE(log.summary().crashed);
}
}  // namespace

TEST(EmergencyController, FollowsThePersonHoldsTheHeightThenDescendsAndLandsSoftly) {
  const control::Params params;
  chain::FlightLog log(params, cut_scenario());
  msg::PlantState last;
  msg::HumanWrench last_wrench;
  chain::EmergencyController local1(params, 1);
  const CutFlight f = fly_with_cut(true, log, last, last_wrench, local1);
  expect_safe_landing(f, log, params);
  // The person pushed for another second after the cut: the vehicle went on along the path
  // the admittance gives for the same force, within its tracking error.
  EXPECT_LT(f.worst_path_distance, 0.25) << "followed the person";
  EXPECT_GT(f.x_end_of_hold - f.x_at_cut, 2.0) << "moved on with the push";
  // Landed: the rotors idle.
  const chain::AgentStage agent1(params, 1);
  const auto idle = agent1.step(local1.step(last, &last_wrench));
  for (double w : idle.rotor_speed_radps) EXPECT_EQ(w, params.controller_model.rotor.speed_min_radps);
}

TEST(EmergencyController, WithoutThePersonsWrenchComesToRestAndLands) {
  const control::Params params;
  chain::FlightLog log(params, cut_scenario());
  msg::PlantState last;
  msg::HumanWrench last_wrench;
  chain::EmergencyController local1(params, 1);
  const CutFlight f = fly_with_cut(false, log, last, last_wrench, local1);
  expect_safe_landing(f, log, params);
  // No push followed: it comes to rest within the failsafe's stopping distance from the speed
  // at the cut (2 v tau), and the admittance's path (pushed on) runs away from it.
  const double tau = params.control.failsafe.stop_time_constant_s;
  EXPECT_LT(std::abs(f.x_end_of_hold - f.x_at_cut), 2.0 * f.speed_at_cut * tau);
  EXPECT_GT(f.worst_path_distance, 0.5) << "the person's path went on without it";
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
  const msg::Allocation sa = a.step(s, nullptr);
  const msg::Allocation sb = b.step(s, nullptr);
  EXPECT_EQ(sa.uav_id, 1);
  EXPECT_EQ(sb.uav_id, 2);
  EXPECT_NEAR(sa.thrust_n + sb.thrust_n, params.controller_model.total_mass_kg() * 9.81, 2.0);
}
