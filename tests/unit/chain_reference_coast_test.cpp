// The position controller's reference while the admittance is lost (chain::ReferenceCoast):
// it follows the person's horizontal force from the last reference, or comes to rest without
// one; when the admittance returns its reference is blended in without a step in position,
// velocity or acceleration, and a large offset fades no faster than the failsafe's descent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tandem/chain/stages.hpp"

using namespace tandem;

namespace {

msg::Reference moving_reference(long long step) {
  msg::Reference r;
  r.header.step = step;
  r.position_m = {0.6, 0.0, 1.5};
  r.velocity_mps = {0.9, 0.0, 0.0};
  r.accel_mps2 = {1.5, 0.0, 0.0};
  r.filtered_force_n = {3.0, 0.0, 0.0};   // a push going on when the admittance was lost
  return r;
}

double largest_change(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  double m = 0.0;
  for (int i = 0; i < 3; ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

}  // namespace

TEST(ReferenceCoast, ComesToRestFromTheLastReference) {
  const control::Params params;
  chain::ReferenceCoast coast(params);
  coast.start(moving_reference(1000));
  msg::Reference r = coast.next(1001, nullptr);
  EXPECT_DOUBLE_EQ(r.position_m[0], 0.6);
  EXPECT_DOUBLE_EQ(r.velocity_mps[0], 0.9);
  for (long long k = 1002; k < 6000; ++k) r = coast.next(k, nullptr);
  EXPECT_LT(std::abs(r.velocity_mps[0]), 1e-3);
  EXPECT_GT(r.position_m[0], 0.6);
  EXPECT_FALSE(coast.handing_back());
}

TEST(ReferenceCoast, TheReturningReferenceIsBlendedInWithoutAStep) {
  const control::Params params;
  const int blend_steps = params.control.failsafe.handback_blend_steps;
  chain::ReferenceCoast coast(params);
  coast.start(moving_reference(1000));
  msg::Reference coasting;
  for (long long k = 1001; k < 1200; ++k) coasting = coast.next(k, nullptr);
  // The returning admittance re-anchored where the vehicle is: a little apart from the coast,
  // at rest and without the push's filtered force, so its acceleration differs by ~0.8 m/s^2.
  msg::Reference fresh = coasting;
  fresh.position_m[0] += 0.02;
  fresh.velocity_mps[0] -= 0.05;
  fresh.accel_mps2 = {-1.4, 0.0, 0.0};
  ASSERT_GT(std::abs(fresh.accel_mps2[0] - coasting.accel_mps2[0]), 0.5) << "the test needs a step to smooth";

  EXPECT_EQ(coast.blend(fresh, 1200).position_m, fresh.position_m) << "no blend before hand_back()";
  coast.hand_back();
  EXPECT_TRUE(coast.handing_back());
  msg::Reference previous = coasting;
  double worst_accel_change = 0.0, worst_position_change = 0.0;
  long long k = 1200;
  for (int i = 0; i < blend_steps; ++i, ++k) {
    fresh.header.step = k;
    const msg::Reference r = coast.blend(fresh, k);
    worst_accel_change = std::max(worst_accel_change, largest_change(r.accel_mps2, previous.accel_mps2));
    worst_position_change = std::max(worst_position_change, largest_change(r.position_m, previous.position_m));
    previous = r;
  }
  // Taken at once the acceleration would step by the whole difference; faded (smoothstep, at
  // most 1.875 / N of it per step), by a small fraction.
  const double step_at_once = std::abs(fresh.accel_mps2[0] - coasting.accel_mps2[0]);
  EXPECT_LT(worst_accel_change, 2.0 * step_at_once / blend_steps + 0.01);
  EXPECT_LT(worst_accel_change, 0.05 * step_at_once);
  EXPECT_LT(worst_position_change, 0.003);
  // Complete: the admittance's own reference from here on.
  EXPECT_FALSE(coast.handing_back());
  EXPECT_EQ(previous.position_m, fresh.position_m);
  EXPECT_EQ(previous.accel_mps2, fresh.accel_mps2);
  EXPECT_EQ(coast.blend(fresh, k).velocity_mps, fresh.velocity_mps);
}

TEST(ReferenceCoast, FollowsThePersonsHorizontalForceAndHoldsTheHeight) {
  const control::Params params;
  chain::ReferenceCoast coast(params);
  coast.start(moving_reference(1000));
  msg::HumanWrench push;
  push.tared = true;
  push.force_n = {4.0, -2.0, 5.0};   // the vertical part is not followed: the height holds
  msg::Reference r;
  for (long long k = 1001; k < 5000; ++k) {
    push.header.step = k;
    r = coast.next(k, &push);
  }
  const auto admittance = chain::failsafe_admittance(params);
  // Four seconds on: the admittance's steady speed F / C' on each horizontal axis.
  EXPECT_NEAR(r.velocity_mps[0], 4.0 / admittance.virtual_damping_nspm(0), 0.01);
  EXPECT_NEAR(r.velocity_mps[1], -2.0 / admittance.virtual_damping_nspm(1), 0.01);
  EXPECT_NEAR(r.position_m[2], 1.5, 1e-9);
  EXPECT_NEAR(r.velocity_mps[2], 0.0, 1e-9);
  // An untared wrench (the bridge still taring) is no push.
  chain::ReferenceCoast untared(params);
  untared.start(moving_reference(1000));
  push.tared = false;
  for (long long k = 1001; k < 6000; ++k) r = untared.next(k, &push);
  EXPECT_LT(std::abs(r.velocity_mps[0]), 1e-3);
}

TEST(ReferenceCoast, ALargeOffsetFadesNoFasterThanTheDescentSpeed) {
  const control::Params params;
  const double dt = params.control.dt_s();
  const double speed = params.control.failsafe.emergency_descent_speed_mps;
  chain::ReferenceCoast coast(params);
  coast.start(moving_reference(1000));
  msg::Reference coasting;
  for (long long k = 1001; k < 3000; ++k) coasting = coast.next(k, nullptr);
  // The admittance's landing went on while the coast held the height: 1.8 m below.
  msg::Reference fresh = coasting;
  fresh.position_m[2] -= 1.8;
  fresh.velocity_mps = fresh.accel_mps2 = {0.0, 0.0, 0.0};
  coast.hand_back();
  msg::Reference previous = coasting;
  double fastest = 0.0;
  long long k = 3000;
  for (; coast.handing_back() && k < 100000; ++k) {
    const msg::Reference r = coast.blend(fresh, k);
    fastest = std::max(fastest, std::abs(r.position_m[2] - previous.position_m[2]) / dt);
    previous = r;
  }
  EXPECT_LE(fastest, speed * 1.001);
  EXPECT_GT(fastest, 0.9 * speed) << "and not slower than needed";
  EXPECT_GE(static_cast<double>(k - 3000) * dt, 1.875 * 1.8 / speed - dt);
  EXPECT_EQ(previous.position_m, fresh.position_m);
}
