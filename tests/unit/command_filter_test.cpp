// Attitude command filter (ERRATA E13).
#include "tandem/control/command_filter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace tc = tandem::control;
using tc::Vec3;

namespace {
tc::CommandFilterParams params(double w, double zeta) {
  tc::CommandFilterParams p;
  p.natural_freq_radps = w;
  p.damping_ratio = zeta;
  return p;
}
}  // namespace

// Critically damped step response: y = u (1 - (1 + w t) e^{-w t}), y' = u w^2 t e^{-w t},
// y'' = u w^2 (1 - w t) e^{-w t}.
TEST(CommandFilter, CriticallyDampedStepMatchesAnalyticResponse) {
  const double w = 60.0, dt = 1e-3;
  const tc::CommandFilter filter(params(w, 1.0), dt);
  const Vec3 u(1.0, -0.5, 2.0);
  tc::CommandFilterState s;
  double worst_value = 0.0, worst_rate = 0.0, worst_accel = 0.0;
  for (int k = 0; k <= 300; ++k) {
    const double t = k * dt;
    const double ewt = std::exp(-w * t);
    const tc::FilteredCommand c = filter.output(s, u);
    for (int a = 0; a < 3; ++a) {
      worst_value = std::max(worst_value, std::abs(c.value[a] - u[a] * (1.0 - (1.0 + w * t) * ewt)));
      worst_rate = std::max(worst_rate, std::abs(c.rate[a] - u[a] * w * w * t * ewt));
      worst_accel = std::max(worst_accel, std::abs(c.accel[a] - u[a] * w * w * (1.0 - w * t) * ewt));
    }
    filter.advance(s, u);
  }
  EXPECT_LT(worst_value, 1e-12);
  EXPECT_LT(worst_rate, 1e-10);    // rates are w times larger than values
  EXPECT_LT(worst_accel, 1e-8);    // and accelerations w^2 times
}

// Underdamped case checks that zeta enters correctly:
// y = 1 - e^{-z w t} (cos(wd t) + z / sqrt(1 - z^2) sin(wd t)), wd = w sqrt(1 - z^2).
TEST(CommandFilter, UnderdampedStepMatchesAnalyticResponse) {
  const double w = 40.0, z = 0.5, dt = 2e-3;
  const tc::CommandFilter filter(params(w, z), dt);
  tc::CommandFilterState s;
  const double wd = w * std::sqrt(1.0 - z * z);
  double worst = 0.0;
  for (int k = 0; k <= 200; ++k) {
    const double t = k * dt;
    const double y = 1.0 - std::exp(-z * w * t) * (std::cos(wd * t) + z / std::sqrt(1.0 - z * z) *
                                                                          std::sin(wd * t));
    worst = std::max(worst, std::abs(filter.output(s, Vec3::Ones()).value.x() - y));
    filter.advance(s, Vec3::Ones());
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(CommandFilter, SteadyStateEqualsInput) {
  const tc::CommandFilter filter(tc::CommandFilterParams{}, 1e-3);
  tc::CommandFilterState s;
  s.value = Vec3(0.3, -0.2, 1.0);
  s.rate = Vec3(5.0, -3.0, 0.0);
  const Vec3 u(-0.1, 0.25, 0.4);
  for (int k = 0; k < 2000; ++k) filter.advance(s, u);
  const tc::FilteredCommand c = filter.output(s, u);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(c.value[a], u[a], 1e-12);
    EXPECT_NEAR(c.rate[a], 0.0, 1e-10);
    EXPECT_NEAR(c.accel[a], 0.0, 1e-8);
  }
}

// The rate is the derivative of the value and the acceleration the derivative of the rate,
// checked by central differences for a varying (sinusoidal, held per step) input.
TEST(CommandFilter, DerivativesAreConsistent) {
  const double dt = 1e-4;
  const tc::CommandFilter filter(tc::CommandFilterParams{}, dt);
  tc::CommandFilterState s;
  std::vector<tc::FilteredCommand> out;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * dt;
    const Vec3 u(0.3 * std::sin(8.0 * t), -0.2 * std::cos(5.0 * t), 0.1);
    out.push_back(filter.output(s, u));
    filter.advance(s, u);
  }
  double worst_rate = 0.0, worst_accel = 0.0;
  for (std::size_t k = 1; k + 1 < out.size(); ++k) {
    for (int a = 0; a < 3; ++a) {
      const double fd_rate = (out[k + 1].value[a] - out[k - 1].value[a]) / (2.0 * dt);
      const double fd_accel = (out[k + 1].rate[a] - out[k - 1].rate[a]) / (2.0 * dt);
      worst_rate = std::max(worst_rate, std::abs(fd_rate - out[k].rate[a]));
      worst_accel = std::max(worst_accel, std::abs(fd_accel - out[k].accel[a]));
    }
  }
  // Peak rate is about 0.1 * 60 / e = 2.2 rad/s and peak accel about 360 rad/s^2 (start-up);
  // the central-difference errors are O(dt^2).
  EXPECT_LT(worst_rate, 1e-3);
  EXPECT_LT(worst_accel, 0.5);
}

TEST(CommandFilter, AxesAreIndependent) {
  const tc::CommandFilter filter(tc::CommandFilterParams{}, 1e-3);
  tc::CommandFilterState s;
  for (int k = 0; k < 50; ++k) filter.advance(s, Vec3(0.0, 0.3, 0.0));
  EXPECT_EQ(s.value.x(), 0.0);
  EXPECT_EQ(s.value.z(), 0.0);
  EXPECT_GT(s.value.y(), 0.0);
}

namespace {
void expect_rejected(const tc::CommandFilterParams& p, double dt, const std::string& name) {
  try {
    tc::CommandFilter f(p, dt);
    ADD_FAILURE() << "no exception for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(CommandFilter, RejectsInvalidParameters) {
  expect_rejected(params(0.0, 1.0), 1e-3, "natural_freq_radps");
  expect_rejected(params(60.0, -1.0), 1e-3, "damping_ratio");
  expect_rejected(params(60.0, 1.0), 0.0, "dt_s");
}

// Saturation (docs/control.md): with limits the command's rate and acceleration stay within
// them, and the approach is shaped so that a large step does not overshoot.
TEST(CommandFilter, LimitsHoldRateAndAccelerationAndDoNotOvershoot) {
  const double dt = 1e-3;
  tc::CommandLimits limits;
  limits.max_rate_radps = Vec3::Constant(1.0);
  limits.max_accel_radps2 = Vec3(4.0, 30.0, 0.1);
  const tc::CommandFilter filter(params(60.0, 1.0), dt, limits);
  const Vec3 u(0.35, -0.35, 0.05);
  tc::CommandFilterState s;
  Vec3 peak_rate = Vec3::Zero(), peak_accel = Vec3::Zero(), overshoot = Vec3::Zero();
  for (int k = 0; k < 4000; ++k) {
    const tc::FilteredCommand c = filter.output(s, u);
    peak_rate = peak_rate.cwiseMax(c.rate.cwiseAbs());
    peak_accel = peak_accel.cwiseMax(c.accel.cwiseAbs());
    overshoot = overshoot.cwiseMax((c.value.cwiseProduct(u.cwiseSign()) - u.cwiseAbs()));
    filter.advance(s, u);
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(peak_rate[a], 1.0 + 1e-9) << a;
    EXPECT_LE(peak_accel[a], limits.max_accel_radps2[a] + 1e-9) << a;
    EXPECT_LT(overshoot[a], 0.01 * std::abs(u[a])) << a;   // the unshaped limited filter overshoots by v^2 / 2a
  }
  EXPECT_NEAR(s.value.x(), u.x(), 1e-3);
  EXPECT_TRUE(filter.limiting(tc::CommandFilterState{}, u));
}

// Without limits (the default CommandLimits) the filter is the exact linear one.
TEST(CommandFilter, InfiniteLimitsAreTheLinearFilter) {
  const double dt = 1e-3;
  const tc::CommandFilter linear(params(60.0, 1.0), dt);
  tc::CommandLimits wide;
  wide.max_rate_radps = Vec3::Constant(1e6);
  wide.max_accel_radps2 = Vec3::Constant(1e9);
  const tc::CommandFilter limited(params(60.0, 1.0), dt, wide);
  tc::CommandFilterState a, b;
  const Vec3 u(0.2, -0.1, 0.05);
  for (int k = 0; k < 500; ++k) {
    EXPECT_FALSE(limited.limiting(b, u));
    linear.advance(a, u);
    limited.advance(b, u);
  }
  EXPECT_EQ(a.value, b.value);
  EXPECT_EQ(a.rate, b.rate);
}
