// chain::FlightReplay: recorded samples, in receive order, give chain::FlightLog the records the
// plant gave it -- each step's own inputs, or the newest earlier one where one is missing.
#include "tandem/chain/flight_replay.hpp"

#include <gtest/gtest.h>

#include "tandem/chain/stages.hpp"

namespace chain = tandem::chain;
namespace msg = tandem::msg;
namespace tc = tandem::control;

namespace {

constexpr int kUavs = 2;

struct Step {
  msg::PlantState state{};
  msg::Reference reference{};
  msg::AttitudeSetpoint setpoint{};
  msg::WrenchCmd wrench{};
  std::vector<msg::RotorCmd> commands = std::vector<msg::RotorCmd>(kUavs);
};

Step step(long long k) {
  Step s;
  const double t = 0.001 * static_cast<double>(k);
  s.state.header.step = s.reference.header.step = s.setpoint.header.step = s.wrench.header.step = k;
  s.state.time_s = t;
  s.state.position_m = {0.5 * t, -0.1 * t, 1.0 + t};
  s.state.human_force_n = {k % 7 == 0 ? 4.0 : 0.0, 0.0, 0.0};
  s.reference.position_m = {0.5 * t + 0.01, 0.0, 1.0};
  s.reference.phase = 2;
  s.setpoint.kv_hat = {2.0, 2.0, 2.0 + t};
  s.wrench.thrust_n = 30.0 + t;
  for (int u = 0; u < kUavs; ++u) {
    s.commands[u].header.step = k;
    s.commands[u].uav_id = static_cast<std::uint8_t>(u + 1);
    s.commands[u].rotor_speed_radps = {600.0 + k % 11, 610.0, 620.0, 630.0 + u};
  }
  return s;
}

tc::Scenario scenario() {
  tc::Scenario s;
  s.name = "replay";
  s.duration_s = 1.0;
  s.takeoff = {1.0, 0.1};
  return s;
}

void direct(chain::FlightLog& log, const Step& s, const msg::Reference& r, const msg::AttitudeSetpoint& sp,
            const msg::WrenchCmd& w, const std::vector<msg::RotorCmd>& cmds) {
  log.record({s.state, r, sp, w, cmds, chain::to_vec3(s.state.human_force_n)});
}

}  // namespace

TEST(FlightReplay, EveryInputOnTimeGivesThePlantsLogBitForBit) {
  const tc::Params params;
  chain::FlightLog expected(params, scenario()), replayed(params, scenario());
  chain::FlightReplay replay(kUavs, replayed, 50);
  for (long long k = 0; k < 1000; ++k) {
    const Step s = step(k);
    direct(expected, s, s.reference, s.setpoint, s.wrench, s.commands);
    // Receive order as in a flight: the state, then each stage's output, the agents last
    // (agent 2 before agent 1 on odd steps).
    replay.add(s.state);
    replay.add(s.reference);
    replay.add(s.setpoint);
    replay.add(s.wrench);
    replay.add(s.commands[k % 2]);
    replay.add(s.commands[1 - k % 2]);
  }
  replay.finish();
  EXPECT_EQ(replay.counts().steps, 1000);
  EXPECT_EQ(replay.counts().inputs_filled, 0);
  ASSERT_EQ(replayed.rows().size(), expected.rows().size());
  for (std::size_t i = 0; i < expected.rows().size(); ++i) {
    ASSERT_EQ(replayed.rows()[i], expected.rows()[i]) << "row " << i;   // doubles compared exactly
  }
  EXPECT_EQ(replayed.summary().force_impulse_ns, expected.summary().force_impulse_ns);
  EXPECT_EQ(replayed.summary().max_position_error_m, expected.summary().max_position_error_m);
  EXPECT_EQ(replayed.summary().final_position_m, expected.summary().final_position_m);
}

TEST(FlightReplay, AMissingInputIsTheNewestEarlierOneAndLateOrGappedSamplesAreCounted) {
  const tc::Params params;
  chain::FlightLog expected(params, scenario()), replayed(params, scenario());
  chain::FlightReplay replay(kUavs, replayed, 20);
  Step held = step(0);
  for (long long k = 0; k < 300; ++k) {
    const Step s = step(k);
    if (k == 150) continue;   // no sample at all of step 150 (a gap in the states)
    const bool setpoint_lost = k >= 100 && k < 110;   // the position controller missed ten steps
    const bool agent2_lost = k == 200;
    if (!setpoint_lost) held.setpoint = s.setpoint;
    if (!agent2_lost) held.commands[1] = s.commands[1];
    std::vector<msg::RotorCmd> cmds{s.commands[0], held.commands[1]};
    direct(expected, s, s.reference, held.setpoint, s.wrench, cmds);
    // A reference that arrives after the next state still counts for its own step.
    if (k % 10 == 3) {
      replay.add(s.state);
      replay.add(step(k - 1).state);   // a repeat of the step before: the first one counts
    } else {
      replay.add(s.state);
    }
    if (!setpoint_lost) replay.add(s.setpoint);
    replay.add(s.wrench);
    replay.add(s.commands[0]);
    if (!agent2_lost) replay.add(s.commands[1]);
    replay.add(s.reference);
  }
  replay.finish();
  replay.add(step(10).reference);   // long after its step was recorded
  EXPECT_EQ(replay.counts().steps, 299);
  EXPECT_EQ(replay.counts().steps_without_state, 0);   // step 150 has no sample: no step at all
  EXPECT_EQ(replay.counts().inputs_filled, 10 + 1);
  EXPECT_GE(replay.counts().late_samples, 1);
  ASSERT_EQ(replayed.rows().size(), expected.rows().size());
  for (std::size_t i = 0; i < expected.rows().size(); ++i) {
    ASSERT_EQ(replayed.rows()[i], expected.rows()[i]) << "row " << i;
  }
}

TEST(FlightReplay, AStepWithInputsButNoStateIsNotLoggedAndIsCounted) {
  const tc::Params params;
  chain::FlightLog log(params, scenario());
  chain::FlightReplay replay(kUavs, log, 5);
  for (long long k = 0; k < 30; ++k) {
    const Step s = step(k);
    if (k != 12) replay.add(s.state);
    replay.add(s.reference);
    replay.add(s.setpoint);
    replay.add(s.wrench);
    replay.add(s.commands[0]);
    replay.add(s.commands[1]);
  }
  replay.finish();
  EXPECT_EQ(replay.counts().steps, 29);
  EXPECT_EQ(replay.counts().steps_without_state, 1);
}
