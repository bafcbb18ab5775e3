// TelemetryInput: in lockstep a step's own sample is recorded when it is in, the newest known
// otherwise; the barrier waits for a live input and not for a lost one; a repeated or stale
// sample of a step already taken is refused; in realtime the newest sample is recorded.
#include <gtest/gtest.h>

#include "tandem/runtime/telemetry_input.hpp"

using tandem::runtime::InputLiveness;
using tandem::runtime::TelemetryInput;

namespace {
struct Sample {
  struct {
    long long step = -1;
  } header;
  double value = 0.0;
};
Sample at(long long step, double value) {
  Sample s;
  s.header.step = step;
  s.value = value;
  return s;
}
// Lost after 3 periods, back after 2 fresh steps, lockstep tolerance 0.
InputLiveness rule() { return InputLiveness(3, 2, 0); }
}  // namespace

TEST(TelemetryInput, LockstepRecordsTheStepsOwnSample) {
  TelemetryInput<Sample> input(rule());
  EXPECT_FALSE(input.ready(0));   // live, and step 0 not in: wait
  ASSERT_TRUE(input.put(at(0, 1.5), true));
  EXPECT_TRUE(input.ready(0));
  EXPECT_EQ(input.take(0).value, 1.5);
  EXPECT_TRUE(input.established());
  ASSERT_TRUE(input.put(at(2, 2.5), true));   // step 2 before step 1
  ASSERT_TRUE(input.put(at(1, 2.0), true));
  EXPECT_EQ(input.take(1).value, 2.0);
  EXPECT_EQ(input.take(2).value, 2.5);
}

TEST(TelemetryInput, AMissingStepRepeatsTheNewestKnownAndALostInputIsNotWaitedFor) {
  TelemetryInput<Sample> input(rule());
  input.put(at(0, 1.0), true);
  EXPECT_EQ(input.take(0).value, 1.0);
  // Steps 1..3 never come: the newest known (step 0's) is recorded, and after 3 periods the
  // input is lost, so the barrier stops waiting for it.
  EXPECT_EQ(input.take(1).value, 1.0);
  EXPECT_TRUE(input.live());
  EXPECT_FALSE(input.ready(2));
  EXPECT_EQ(input.take(2).value, 1.0);
  EXPECT_EQ(input.take(3).value, 1.0);
  EXPECT_FALSE(input.live());
  EXPECT_TRUE(input.ready(4));
  // A late sample of step 2 (decided without it) is not an error: it is the newest known, and
  // step 4 records it.
  EXPECT_TRUE(input.put(at(2, 9.0), true));
  EXPECT_FALSE(input.live());
  EXPECT_EQ(input.take(4).value, 9.0);
  // A step whose own sample was taken refuses a second one.
  input.put(at(5, 5.0), true);
  EXPECT_EQ(input.take(5).value, 5.0);
  EXPECT_FALSE(input.put(at(5, 7.0), true));
  // Two fresh steps (5 and 6) hand it back.
  EXPECT_FALSE(input.live());
  input.put(at(6, 6.0), true);
  EXPECT_EQ(input.take(6).value, 6.0);
  EXPECT_TRUE(input.live());
}

TEST(TelemetryInput, ARepeatedStepIsRefused) {
  TelemetryInput<Sample> input(rule());
  EXPECT_TRUE(input.put(at(4, 1.0), true));
  EXPECT_FALSE(input.put(at(4, 2.0), true));
  EXPECT_EQ(input.take(4).value, 1.0);
}

TEST(TelemetryInput, BeforeAnySampleTheValueIsTheDefault) {
  TelemetryInput<Sample> input(rule());
  EXPECT_FALSE(input.established());
  EXPECT_EQ(input.take(0).value, 0.0);
  EXPECT_EQ(input.newest().header.step, -1);
}

TEST(TelemetryInput, RealtimeRecordsTheNewestAndKeepsNoSteps) {
  TelemetryInput<Sample> input(rule());
  EXPECT_TRUE(input.put(at(5, 5.0), false));
  EXPECT_TRUE(input.put(at(3, 3.0), false));   // older: accepted, not the newest
  EXPECT_TRUE(input.put(at(5, 5.5), false));   // a repeat is not refused in realtime
  EXPECT_EQ(input.newest().value, 5.0);
  EXPECT_FALSE(input.ready(5));   // nothing kept per step
}
