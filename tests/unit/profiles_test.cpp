// Quintic (minimum-jerk) take-off and landing profile (ERRATA E18).
#include "tandem/control/profiles.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace tc = tandem::control;

TEST(Quintic, Endpoints) {
  const auto a = tc::quintic(0.0, 4.0, 0.0, 1.5);
  EXPECT_EQ(a.value, 0.0);
  EXPECT_EQ(a.rate, 0.0);
  EXPECT_EQ(a.accel, 0.0);
  const auto b = tc::quintic(4.0, 4.0, 0.0, 1.5);
  EXPECT_EQ(b.value, 1.5);
  EXPECT_EQ(b.rate, 0.0);
  EXPECT_EQ(b.accel, 0.0);
  // Clamped outside [0, T].
  EXPECT_EQ(tc::quintic(-1.0, 4.0, 0.2, 1.5).value, 0.2);
  EXPECT_EQ(tc::quintic(9.0, 4.0, 0.2, 1.5).value, 1.5);
  EXPECT_EQ(tc::quintic(9.0, 4.0, 0.2, 1.5).rate, 0.0);
}

// Zero rate and acceleration at both ends also in the limit: rate ~ 30 delta t^2 / T^3 and
// accel ~ 60 delta t / T^3 near t = 0 (and symmetrically near T).
TEST(Quintic, ZeroRateAndAccelerationNearBothEnds) {
  const double T = 4.0, d = 1.5, h = 1e-4;
  for (double t : {h, T - h}) {
    const auto p = tc::quintic(t, T, 0.0, d);
    // Leading terms only: the next ones are smaller by a factor of order h / T.
    const double rate = 30.0 * d * h * h / (T * T * T);
    const double accel = 60.0 * d * h / (T * T * T);
    EXPECT_NEAR(p.rate, rate, 1e-3 * rate);
    EXPECT_NEAR(std::abs(p.accel), accel, 1e-3 * accel);
  }
  EXPECT_GT(tc::quintic(h, T, 0.0, d).accel, 0.0);       // speeding up at the start
  EXPECT_LT(tc::quintic(T - h, T, 0.0, d).accel, 0.0);   // slowing down at the end
}

// s(1/2) = 1/2, s'(1/2) = 30/16, s''(1/2) = 0.
TEST(Quintic, Midpoint) {
  const double T = 4.0;
  const auto p = tc::quintic(T / 2.0, T, 0.5, 2.0);
  EXPECT_NEAR(p.value, 1.25, 1e-15);
  EXPECT_NEAR(p.rate, 1.5 * 1.875 / T, 1e-15);
  EXPECT_NEAR(p.accel, 0.0, 1e-14);
  // Descending profile (landing) mirrors it.
  const auto q = tc::quintic(T / 2.0, T, 2.0, 0.5);
  EXPECT_NEAR(q.value, 1.25, 1e-15);
  EXPECT_NEAR(q.rate, -1.5 * 1.875 / T, 1e-15);
}

// The extreme accelerations are +-(10 / sqrt 3) delta / T^2 at tau = 1/2 -+ sqrt(3)/6.
TEST(Quintic, PeakAcceleration) {
  const double T = 3.0, d = 2.0;
  const double tau = 0.5 - std::sqrt(3.0) / 6.0;
  EXPECT_NEAR(tc::quintic(tau * T, T, 0.0, d).accel, 10.0 / std::sqrt(3.0) * d / (T * T), 1e-12);
  EXPECT_NEAR(tc::quintic((1.0 - tau) * T, T, 0.0, d).accel, -10.0 / std::sqrt(3.0) * d / (T * T),
              1e-12);
}

TEST(Quintic, RateAndAccelerationMatchFiniteDifferences) {
  const double T = 4.0, from = 0.3, to = 1.8, h = 1e-5;
  for (double t = 0.1; t < T - 0.05; t += 0.137) {
    const auto m = tc::quintic(t - h, T, from, to);
    const auto p = tc::quintic(t, T, from, to);
    const auto n = tc::quintic(t + h, T, from, to);
    EXPECT_NEAR(p.rate, (n.value - m.value) / (2 * h), 1e-8) << t;
    EXPECT_NEAR(p.accel, (n.rate - m.rate) / (2 * h), 1e-8) << t;
  }
}

TEST(Quintic, DegenerateDurations) {
  const auto p = tc::quintic(0.0, 0.0, 0.0, 1.5);
  EXPECT_EQ(p.value, 1.5);
  EXPECT_EQ(p.rate, 0.0);
  EXPECT_THROW(tc::quintic(0.0, -1.0, 0.0, 1.5), std::invalid_argument);
}
