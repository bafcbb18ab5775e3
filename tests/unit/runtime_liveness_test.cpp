#include <gtest/gtest.h>

#include "tandem/runtime/liveness.hpp"

using tandem::runtime::InputLiveness;

TEST(InputLiveness, LostAfterStalePeriodsAndBackAfterConsecutiveFresh) {
  InputLiveness in(3, 5, 0);
  for (long long k = 0; k < 10; ++k) {
    in.saw(k);
    EXPECT_FALSE(in.evaluate(k).has_value());
    EXPECT_TRUE(in.live());
  }
  // Steps 10, 11 missing: still live (age 1, 2); step 12: age 3 -> lost.
  EXPECT_FALSE(in.evaluate(10).has_value());
  EXPECT_FALSE(in.evaluate(11).has_value());
  const auto lost = in.evaluate(12);
  ASSERT_TRUE(lost.has_value());
  EXPECT_FALSE(lost->now_live);
  EXPECT_FALSE(in.live());
  // Four fresh, one gap, then five fresh: handed back on the fifth consecutive one only.
  long long k = 13;
  for (int i = 0; i < 4; ++i, ++k) {
    in.saw(k);
    EXPECT_FALSE(in.evaluate(k).has_value());
  }
  EXPECT_FALSE(in.evaluate(k++).has_value());
  for (int i = 0; i < 4; ++i, ++k) {
    in.saw(k);
    EXPECT_FALSE(in.evaluate(k).has_value());
    EXPECT_FALSE(in.live());
  }
  in.saw(k);
  const auto back = in.evaluate(k);
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(back->now_live);
  EXPECT_TRUE(in.live());
}

TEST(InputLiveness, RealtimeToleratesThePreviousPeriod) {
  InputLiveness in(3, 2, 1);
  in.saw(5);
  EXPECT_TRUE(in.fresh(6));
  EXPECT_FALSE(in.fresh(7));
  EXPECT_EQ(in.age(8), 3);
}

TEST(InputLiveness, NeverSeenIsNotDeclaredLost) {
  // Before the first sample (start-up) there is nothing to lose.
  InputLiveness in(3, 2, 0);
  for (long long k = 0; k < 10; ++k) EXPECT_FALSE(in.evaluate(k).has_value());
  EXPECT_TRUE(in.live());
}

TEST(InputLiveness, AGapInTheConsumersOwnClockIsNotALossOfItsInput) {
  // Realtime, 50 periods: the consumer was stopped from step 100 to 300 while its input kept
  // coming; after the gap the input gets 50 periods to show up before it counts as lost.
  InputLiveness in(50, 10, 1);
  for (long long k = 0; k <= 100; ++k) {
    in.saw(k);
    EXPECT_FALSE(in.evaluate(k).has_value());
  }
  EXPECT_FALSE(in.evaluate(300).has_value()) << "its own stall is not the input's loss";
  EXPECT_TRUE(in.live());
  EXPECT_EQ(in.age(300), 1);
  in.saw(300);
  for (long long k = 301; k < 320; ++k) {
    in.saw(k);
    EXPECT_FALSE(in.evaluate(k).has_value());
    EXPECT_TRUE(in.live());
  }
  // An input really lost in the gap is still declared lost, 50 periods after it.
  InputLiveness lost_input(50, 10, 1);
  for (long long k = 0; k <= 100; ++k) {
    lost_input.saw(k);
    lost_input.evaluate(k);
  }
  for (long long k = 300; k < 349; ++k) EXPECT_FALSE(lost_input.evaluate(k).has_value()) << k;
  const auto lost = lost_input.evaluate(349);
  ASSERT_TRUE(lost.has_value());
  EXPECT_FALSE(lost->now_live);
  // Small gaps (a few dropped periods) change nothing: lost 50 periods after the last sample.
  InputLiveness steady(50, 10, 1);
  steady.saw(0);
  steady.evaluate(0);
  for (long long k = 3; k < 50; k += 3) EXPECT_FALSE(steady.evaluate(k).has_value());
  ASSERT_TRUE(steady.evaluate(51).has_value());
}
