#include "tandem/control/live_push.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace tc = tandem::control;

namespace {
constexpr double kDt = 0.001;
}  // namespace

TEST(LivePush, NothingBeforeTheFirstCommand) {
  tc::LivePush push(tc::LivePushParams{}, kDt);
  EXPECT_EQ(push.force_at(0), tc::Vec3::Zero());
  EXPECT_EQ(push.force_at(100), tc::Vec3::Zero());
}

TEST(LivePush, HoldsForItsHoldTimeFromTheNextStep) {
  tc::LivePush push(tc::LivePushParams{}, kDt);
  EXPECT_EQ(push.force_at(9), tc::Vec3::Zero());
  const auto outcome = push.command({4.0, 0.0, 0.0}, 0.25);
  EXPECT_EQ(outcome.verdict, tc::LivePush::Verdict::accepted);
  EXPECT_TRUE(outcome.reason.empty());
  int steps_pushed = 0;
  for (long long k = 10; k < 1000; ++k) {
    const tc::Vec3 f = push.force_at(k);
    if (f.x() == 4.0) ++steps_pushed;
    else EXPECT_EQ(f, tc::Vec3::Zero()) << k;
  }
  EXPECT_EQ(steps_pushed, 250);   // 0.25 s at 1 kHz, steps 10 .. 259
  EXPECT_EQ(push.counts().commands, 1);
  EXPECT_NEAR(push.counts().impulse_ns.x(), 4.0 * 0.25, 1e-12);   // the force applied, integrated
  EXPECT_EQ(push.counts().impulse_ns.y(), 0.0);
}

TEST(LivePush, ANewerCommandReplacesAndZeroHoldReleases) {
  tc::LivePush push(tc::LivePushParams{}, kDt);
  push.command({4.0, 0.0, 0.0}, 0.5);
  EXPECT_EQ(push.force_at(0).x(), 4.0);
  push.command({0.0, -3.0, 0.0}, 0.5);
  EXPECT_EQ(push.force_at(1), tc::Vec3(0.0, -3.0, 0.0));
  push.command({0.0, -3.0, 0.0}, 0.0);
  EXPECT_EQ(push.force_at(2), tc::Vec3::Zero());
  EXPECT_EQ(push.force_at(3), tc::Vec3::Zero());
}

TEST(LivePush, AForceAboveTheLimitIsAppliedAtTheLimitAlongIt) {
  tc::LivePushParams p;
  p.max_force_n = 10.0;
  tc::LivePush push(p, kDt);
  const auto outcome = push.command({30.0, 40.0, 0.0}, 0.1);   // 50 N
  EXPECT_EQ(outcome.verdict, tc::LivePush::Verdict::limited);
  EXPECT_NE(outcome.reason.find("|force_n| = 50 N above plant.live_push.max_force_n 10 N"), std::string::npos) << outcome.reason;
  const tc::Vec3 f = push.force_at(0);
  EXPECT_NEAR(f.x(), 6.0, 1e-12);
  EXPECT_NEAR(f.y(), 8.0, 1e-12);
  EXPECT_EQ(push.counts().limited, 1);
  EXPECT_EQ(push.counts().rejected, 0);
}

TEST(LivePush, AHoldAboveTheLimitIsCut) {
  tc::LivePushParams p;
  p.max_hold_s = 0.1;
  tc::LivePush push(p, kDt);
  const auto outcome = push.command({1.0, 0.0, 0.0}, 5.0);
  EXPECT_EQ(outcome.verdict, tc::LivePush::Verdict::limited);
  EXPECT_NE(outcome.reason.find("hold_s = 5 s above plant.live_push.max_hold_s 0.1 s"), std::string::npos) << outcome.reason;
  EXPECT_EQ(push.force_at(0).x(), 1.0);
  EXPECT_EQ(push.force_at(99).x(), 1.0);
  EXPECT_EQ(push.force_at(100), tc::Vec3::Zero());
}

TEST(LivePush, NonFiniteCommandsAreRejectedAndChangeNothing) {
  tc::LivePush push(tc::LivePushParams{}, kDt);
  push.command({2.0, 0.0, 0.0}, 1.0);
  EXPECT_EQ(push.force_at(0).x(), 2.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto bad_force = push.command({nan, 0.0, 0.0}, 0.5);
  EXPECT_EQ(bad_force.verdict, tc::LivePush::Verdict::rejected);
  EXPECT_NE(bad_force.reason.find("force_n = [nan, 0, 0]: expected finite components"), std::string::npos) << bad_force.reason;
  const auto bad_hold = push.command({1.0, 0.0, 0.0}, -1.0);
  EXPECT_EQ(bad_hold.verdict, tc::LivePush::Verdict::rejected);
  EXPECT_NE(bad_hold.reason.find("hold_s = -1: expected a finite hold >= 0"), std::string::npos) << bad_hold.reason;
  const auto inf_hold = push.command({1.0, 0.0, 0.0}, std::numeric_limits<double>::infinity());
  EXPECT_EQ(inf_hold.verdict, tc::LivePush::Verdict::rejected);
  // The accepted command still acts.
  EXPECT_EQ(push.force_at(1).x(), 2.0);
  EXPECT_EQ(push.counts().commands, 4);
  EXPECT_EQ(push.counts().rejected, 3);
  EXPECT_EQ(push.counts().limited, 0);
}
