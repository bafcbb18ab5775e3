// ChainTiming: a step's latency is the time from its state to the last of the n agents'
// answers, a step with a late or missing command is a missed deadline, and summary.json's
// timing says so.
#include <gtest/gtest.h>

#include "tandem/runtime/chain_timing.hpp"

using tandem::runtime::ChainTiming;

TEST(ChainTiming, AStepsLatencyIsToTheLastOfTheAgentsAnswers) {
  ChainTiming timing(2);
  timing.state_published(7, 1'000'000);
  timing.command_arrived(7, 1'300'000);   // agent 1 after 300 µs
  EXPECT_EQ(timing.latency().samples, 0u);   // one of two: no latency yet
  timing.command_arrived(7, 1'800'000);   // agent 2 after 800 µs: the step's latency
  const auto lat = timing.latency();
  ASSERT_EQ(lat.samples, 1u);
  EXPECT_DOUBLE_EQ(lat.max_us, 800.0);
}

TEST(ChainTiming, ASlotIsReusedOnlyWhenItsStateIsPublishedAgain) {
  ChainTiming timing(1);
  timing.state_published(3, 0);
  timing.command_arrived(3, 100'000);
  // The step kStepsInFlight later shares the slot: its own publication resets the count.
  const long long later = 3 + static_cast<long long>(ChainTiming::kStepsInFlight);
  timing.state_published(later, 5'000'000);
  timing.command_arrived(later, 5'250'000);
  const auto lat = timing.latency();
  ASSERT_EQ(lat.samples, 2u);
  EXPECT_DOUBLE_EQ(lat.percentiles_us.front(), 100.0);
  EXPECT_DOUBLE_EQ(lat.max_us, 250.0);
}

TEST(ChainTiming, ALateOrMissingCommandMakesTheStepAMissedDeadline) {
  ChainTiming timing(2);
  timing.step_decided(0, 0);
  timing.step_decided(1, 0);
  timing.step_decided(0, 2);
  timing.step_decided(1, 1);
  EXPECT_EQ(timing.deadline_misses(), 3u);
  EXPECT_EQ(timing.late_commands(), 2u);
  EXPECT_EQ(timing.missing_commands(), 3u);
}

TEST(ChainTiming, TheSummaryHoldsTheTalliesTheLatencyAndTheClocksStalls) {
  ChainTiming timing(1);
  timing.state_published(0, 0);
  timing.command_arrived(0, 2'000'000);
  timing.step_decided(1, 0);
  const auto without_clock = timing.to_json(nullptr, 1000.0);
  EXPECT_EQ(without_clock["deadline_misses"], 1);
  EXPECT_EQ(without_clock["late_commands"], 1);
  EXPECT_EQ(without_clock["missing_commands"], 0);
  EXPECT_EQ(without_clock["overruns"], 0);
  EXPECT_TRUE(without_clock["stalls"].is_array());
  EXPECT_TRUE(without_clock["stalls"].empty());
  EXPECT_EQ(without_clock["rate_hz"], 1000.0);
  EXPECT_EQ(without_clock["state_to_rotor_cmd_latency_us"]["samples"], 1);
  EXPECT_EQ(without_clock["state_to_rotor_cmd_latency_us"]["max"], 2000.0);
  EXPECT_EQ(without_clock["state_to_rotor_cmd_latency_us"]["percentiles"].size(), 101u);

  // A clock that was far behind once (a 1 ms period, waited for 40 ms later): one stall.
  tandem::runtime::PeriodicClock clock(1'000'000);
  timespec pause{0, 40'000'000};
  nanosleep(&pause, nullptr);
  clock.wait_for_step(1);
  const auto with_clock = timing.to_json(&clock, 1000.0);
  EXPECT_EQ(with_clock["overruns"], 1);
  ASSERT_EQ(with_clock["stalls"].size(), 1u);
  EXPECT_EQ(with_clock["stalls"][0]["step"], 1);
  EXPECT_DOUBLE_EQ(with_clock["stalls"][0]["t_s"].get<double>(), 0.001);
  EXPECT_GE(with_clock["stalls"][0]["behind_ms"].get<double>(), 38.0);
}
