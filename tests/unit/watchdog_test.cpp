#include "tandem/control/watchdog.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace tc = tandem::control;

namespace {
double deg(double d) { return d * std::numbers::pi / 180.0; }
}  // namespace

TEST(LossOfControlWatchdog, QuietForAHealthyPushAttitude) {
  const tc::LossOfControlWatchdog w(tc::FailsafeParams{});
  EXPECT_FALSE(w.check({deg(10), deg(-8), deg(170)}, {0.5, -0.7, 3.0}));   // yaw and yaw rate free
}

TEST(LossOfControlWatchdog, TripsOnCombinedTiltNotEachAxisAlone) {
  tc::FailsafeParams p;
  p.watchdog_max_tilt_deg = 35.0;
  const tc::LossOfControlWatchdog w(p);
  // 26 deg roll and 26 deg pitch: each below the limit, the tilt of the thrust axis is ~36.3 deg.
  const auto why = w.check({deg(26), deg(26), 0.0}, tc::Vec3::Zero());
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("tilt 36."), std::string::npos) << *why;
  EXPECT_FALSE(w.check({deg(24), deg(24), 0.0}, tc::Vec3::Zero()));   // ~33.6 deg
}

TEST(LossOfControlWatchdog, TripsOnRollPitchRate) {
  tc::FailsafeParams p;
  p.watchdog_max_body_rate_radps = 4.0;
  const tc::LossOfControlWatchdog w(p);
  EXPECT_FALSE(w.check(tc::Vec3::Zero(), {2.8, 2.8, 0.0}));   // 3.96 rad/s
  const auto why = w.check(tc::Vec3::Zero(), {3.0, 3.0, 0.0});
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("rate 4.24"), std::string::npos) << *why;
}

TEST(LossOfControlWatchdog, NonFiniteStateTrips) {
  const tc::LossOfControlWatchdog w(tc::FailsafeParams{});
  EXPECT_TRUE(w.check({std::numeric_limits<double>::quiet_NaN(), 0, 0}, tc::Vec3::Zero()));
  EXPECT_TRUE(w.check(tc::Vec3::Zero(), {0, std::numeric_limits<double>::infinity(), 0}));
}

TEST(LossOfControlWatchdog, RejectsBadLimits) {
  tc::FailsafeParams p;
  p.watchdog_max_tilt_deg = 120.0;
  EXPECT_THROW(tc::LossOfControlWatchdog{p}, std::invalid_argument);
  p = {};
  p.watchdog_max_body_rate_radps = 0.0;
  EXPECT_THROW(tc::LossOfControlWatchdog{p}, std::invalid_argument);
}

TEST(StateLossRamp, HoldsThenRampsThrustLinearlyToZero) {
  tc::FailsafeParams p;
  p.state_loss_hold_s = 0.5;
  p.state_loss_ramp_s = 2.0;
  EXPECT_EQ(tc::state_loss_speed_scale(p, 0.0), 1.0);
  EXPECT_EQ(tc::state_loss_speed_scale(p, 0.5), 1.0);
  // Halfway through the ramp the thrust (speed squared) is half.
  const double s = tc::state_loss_speed_scale(p, 1.5);
  EXPECT_NEAR(s * s, 0.5, 1e-12);
  EXPECT_NEAR(std::pow(tc::state_loss_speed_scale(p, 1.0), 2), 0.75, 1e-12);
  EXPECT_EQ(tc::state_loss_speed_scale(p, 2.5), 0.0);
  EXPECT_EQ(tc::state_loss_speed_scale(p, 100.0), 0.0);
  EXPECT_EQ(tc::state_loss_speed_scale(p, std::numeric_limits<double>::quiet_NaN()), 1.0);
}
