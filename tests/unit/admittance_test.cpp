// Admittance generator (eq. equ4 with ERRATA E14, E15, E16).
#include "tandem/control/admittance.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace tc = tandem::control;
using tc::Vec3;

namespace {

constexpr double kDt = 1e-3;

struct Segment {
  long long steps;
  Vec3 force;
  bool above_threshold;   // stated by construction, not derived from the gate under test
};

tc::AdmittanceParams params_with(const Vec3& m, const Vec3& c, const Vec3& k, double tau) {
  tc::AdmittanceParams p;
  p.virtual_mass_kg = m;
  p.virtual_damping_nspm = c;
  p.virtual_stiffness_npm = k;
  p.force_lowpass_time_constant_s = tau;
  p.force_threshold_n = 1.0;
  return p;
}

// A push of several pulses of different size, direction and length, with gaps, one of them
// below the 1 N threshold (norm 0.54 N).
std::vector<Segment> push_sequence() {
  return {
      {500, Vec3(3.0, -2.0, 1.5), true},
      {300, Vec3::Zero(), false},
      {1200, Vec3(-5.0, 0.5, 2.0), true},
      {100, Vec3(0.4, 0.3, 0.2), false},
      {750, Vec3(0.0, 4.0, -6.0), true},
      {37, Vec3(0.8, 0.8, 0.0), true},   // each component below 1 N, the norm (1.13 N) above
  };
}

// Reference RK4 of the continuous per-axis system [e, v, f] driven by u (held), with tau = 0
// meaning f follows u instantly.
struct AxisState {
  double e, v, f;
};

AxisState rk4_axis(AxisState s, double u, double m, double c, double k, double tau, double dt,
                   int substeps) {
  const double h = dt / substeps;
  auto deriv = [&](const AxisState& x) {
    const double f = tau > 0.0 ? x.f : u;
    return AxisState{x.v, (f - c * x.v - k * x.e) / m, tau > 0.0 ? (u - x.f) / tau : 0.0};
  };
  for (int i = 0; i < substeps; ++i) {
    const AxisState k1 = deriv(s);
    const AxisState k2 = deriv({s.e + 0.5 * h * k1.e, s.v + 0.5 * h * k1.v, s.f + 0.5 * h * k1.f});
    const AxisState k3 = deriv({s.e + 0.5 * h * k2.e, s.v + 0.5 * h * k2.v, s.f + 0.5 * h * k2.f});
    const AxisState k4 = deriv({s.e + h * k3.e, s.v + h * k3.v, s.f + h * k3.f});
    s.e += h / 6.0 * (k1.e + 2 * k2.e + 2 * k3.e + k4.e);
    s.v += h / 6.0 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
    s.f += h / 6.0 * (k1.f + 2 * k2.f + 2 * k3.f + k4.f);
  }
  if (tau == 0.0) s.f = u;
  return s;
}

}  // namespace

// Acceptance: with K = 0, M a + C v = f, so once the push is over and everything has settled
// the reference has moved by exactly (sum of gated F dt) / C, whatever M and tau are.
TEST(Admittance, ZeroStiffnessDisplacementEqualsImpulseOverDamping) {
  const Vec3 damping(1.54, 1.2, 2.0);
  const Vec3 hold(0.3, -1.0, 1.5);
  for (double mass : {0.5, 0.95, 1.5}) {
    for (double tau : {0.3, 0.0}) {
      const tc::Admittance adm(params_with(Vec3::Constant(mass), damping, Vec3::Zero(), tau), kDt);
      tc::AdmittanceState s = tc::Admittance::at_rest(hold);
      Vec3 expected_impulse = Vec3::Zero();
      for (const Segment& seg : push_sequence()) {
        if (seg.above_threshold) expected_impulse += seg.force * (static_cast<double>(seg.steps) * kDt);
        for (long long i = 0; i < seg.steps; ++i) adm.advance(s, seg.force);
      }
      for (int i = 0; i < 40000; ++i) adm.advance(s, Vec3::Zero());   // 40 s of settling

      const Vec3 expected_move = expected_impulse.cwiseQuotient(damping);
      for (int a = 0; a < 3; ++a) {
        SCOPED_TRACE("M = " + std::to_string(mass) + ", tau = " + std::to_string(tau) +
                     ", axis " + std::to_string(a));
        EXPECT_NEAR(s.position_m[a] - hold[a], expected_move[a], 1e-9);
        EXPECT_NEAR(s.gated_impulse_ns[a], expected_impulse[a], 1e-9);
        EXPECT_NEAR(s.velocity_mps[a], 0.0, 1e-9);
        EXPECT_EQ(s.hold_point_m[a], hold[a]);
      }
      // The push really moved the reference (guards against a trivially passing test).
      EXPECT_GT(expected_move.cwiseAbs().minCoeff(), 0.5);
    }
  }
}

TEST(Admittance, ForcesAtOrBelowThresholdMoveNothing) {
  const tc::Admittance adm(params_with(Vec3::Constant(0.95), Vec3::Constant(1.54), Vec3::Zero(), 0.3),
                           kDt);
  const Vec3 hold(0.0, 0.0, 1.5);
  tc::AdmittanceState s = tc::Admittance::at_rest(hold);
  const std::vector<Vec3> weak = {Vec3(0.6, 0.6, 0.5), Vec3(0.0, 0.0, 1.0), Vec3(-0.9, 0.1, -0.2),
                                  Vec3(0.0, -0.99, 0.0)};
  for (const Vec3& f : weak) {
    EXPECT_EQ(adm.gate(f), Vec3::Zero());
    for (int i = 0; i < 2000; ++i) adm.advance(s, f);
  }
  EXPECT_EQ(s.position_m, hold);
  EXPECT_EQ(s.velocity_mps, Vec3::Zero());
  EXPECT_EQ(s.filtered_force_n, Vec3::Zero());
  EXPECT_EQ(s.gated_impulse_ns, Vec3::Zero());
}

TEST(Admittance, GatePassesStrongForcesUnchanged) {
  const tc::Admittance adm(tc::AdmittanceParams{}, kDt);
  const Vec3 f(0.8, 0.8, 0.0);   // norm 1.131 > 1 although every component is below 1
  EXPECT_EQ(adm.gate(f), f);
  EXPECT_EQ(adm.gate(Vec3(0.0, 0.0, -1.0000001)), Vec3(0.0, 0.0, -1.0000001));
  EXPECT_EQ(adm.gate(Vec3(0.0, 0.0, -1.0)), Vec3::Zero());
}

TEST(Admittance, StiffnessHoldsOffsetUnderForceAndReturnsToHoldPoint) {
  const Vec3 k(4.0, 2.5, 8.0);
  const tc::Admittance adm(params_with(Vec3::Constant(0.95), Vec3::Constant(1.54), k, 0.3), kDt);
  const Vec3 hold(1.0, 2.0, 1.5);
  tc::AdmittanceState s = tc::Admittance::at_rest(hold);
  const Vec3 force(6.0, -3.0, 2.0);
  for (int i = 0; i < 40000; ++i) adm.advance(s, force);
  // Static balance of the spring: K (R_r - R_d) = F.
  const Vec3 offset = s.position_m - hold;
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(offset[a], force[a] / k[a], 1e-9);
  for (int i = 0; i < 40000; ++i) adm.advance(s, Vec3::Zero());
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(s.position_m[a], hold[a], 1e-9);
    EXPECT_NEAR(s.velocity_mps[a], 0.0, 1e-9);
  }
}

TEST(Admittance, DiscretisationMatchesFineRk4) {
  const Vec3 m(0.95, 0.5, 2.0);
  const Vec3 c(1.54, 0.7, 3.0);
  const Vec3 k(0.0, 1.5, 4.0);
  for (double tau : {0.3, 0.05, 0.0}) {
    SCOPED_TRACE("tau = " + std::to_string(tau));
    const tc::Admittance adm(params_with(m, c, k, tau), kDt);
    const Vec3 hold(0.0, 0.0, 1.5);
    tc::AdmittanceState s = tc::Admittance::at_rest(hold);
    AxisState ref[3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    double worst = 0.0;
    for (int step = 0; step < 6000; ++step) {
      // A varying force, switched every 250 steps, with a zero gap in the middle.
      const int block = step / 250;
      Vec3 f = Vec3(std::sin(1.3 * block) * 7.0, std::cos(0.7 * block) * 5.0, 3.0 - 0.4 * block);
      if (block == 10 || block == 11) f.setZero();
      adm.advance(s, f);
      for (int a = 0; a < 3; ++a) {
        // The gate is the identity for these forces (all well above 1 N), or they are zero.
        ref[a] = rk4_axis(ref[a], f[a], m[a], c[a], k[a], tau, kDt, 50);
        worst = std::max({worst, std::abs(s.position_m[a] - hold[a] - ref[a].e),
                          std::abs(s.velocity_mps[a] - ref[a].v),
                          std::abs(s.filtered_force_n[a] - ref[a].f)});
      }
    }
    EXPECT_LT(worst, 1e-6);
  }
}

TEST(Admittance, AccelerationIsTheDerivativeOfVelocity) {
  const tc::Admittance adm(
      params_with(Vec3::Constant(0.95), Vec3::Constant(1.54), Vec3(0.0, 2.0, 5.0), 0.3), 1e-4);
  tc::AdmittanceState s = tc::Admittance::at_rest(Vec3(0.0, 0.0, 1.5));
  const Vec3 f(4.0, -3.0, 2.0);
  std::vector<tc::AdmittanceState> trace;
  for (int i = 0; i < 20000; ++i) {
    trace.push_back(s);
    adm.advance(s, f);
  }
  for (std::size_t i = 1; i + 1 < trace.size(); i += 997) {
    const Vec3 fd = (trace[i + 1].velocity_mps - trace[i - 1].velocity_mps) / (2.0 * 1e-4);
    const Vec3 acc = adm.acceleration(trace[i]);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(acc[a], fd[a], 1e-5) << "sample " << i;
  }
}

// Without filter and damping the model is a pure mass: one step of F gives v = F dt / M and
// x = F dt^2 / (2 M) exactly.
TEST(Admittance, UnfilteredPureMassStep) {
  const Vec3 m(0.5, 1.0, 2.0);
  const tc::Admittance adm(params_with(m, Vec3::Zero(), Vec3::Zero(), 0.0), 0.01);
  tc::AdmittanceState s = tc::Admittance::at_rest(Vec3::Zero());
  const Vec3 f(2.0, -3.0, 4.0);
  adm.advance(s, f);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(s.velocity_mps[a], f[a] * 0.01 / m[a], 1e-15);
    EXPECT_NEAR(s.position_m[a], f[a] * 0.01 * 0.01 / (2.0 * m[a]), 1e-15);
    EXPECT_EQ(s.filtered_force_n[a], f[a]);
  }
  // And the acceleration of that state is F / M.
  const Vec3 acc = adm.acceleration(s);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(acc[a], f[a] / m[a], 1e-12);
}

TEST(Admittance, AtRestIsAtTheHoldPoint) {
  const Vec3 hold(1.0, -2.0, 3.0);
  const tc::AdmittanceState s = tc::Admittance::at_rest(hold);
  EXPECT_EQ(s.position_m, hold);
  EXPECT_EQ(s.hold_point_m, hold);
  EXPECT_EQ(s.velocity_mps, Vec3::Zero());
  EXPECT_EQ(s.filtered_force_n, Vec3::Zero());
  EXPECT_EQ(s.gated_impulse_ns, Vec3::Zero());
  const tc::Admittance adm(tc::AdmittanceParams{}, kDt);
  EXPECT_EQ(adm.acceleration(s), Vec3::Zero());
}

namespace {
void expect_rejected(const tc::AdmittanceParams& p, double dt, const std::string& name) {
  try {
    tc::Admittance adm(p, dt);
    ADD_FAILURE() << "no exception for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Admittance, RejectsInvalidParameters) {
  tc::AdmittanceParams p;
  p.virtual_mass_kg.y() = 0.0;
  expect_rejected(p, kDt, "virtual_mass_kg.y");
  p = {};
  p.virtual_damping_nspm.z() = -0.1;
  expect_rejected(p, kDt, "virtual_damping_nspm.z");
  p = {};
  p.virtual_stiffness_npm.x() = -1.0;
  expect_rejected(p, kDt, "virtual_stiffness_npm.x");
  p = {};
  p.force_threshold_n = -1.0;
  expect_rejected(p, kDt, "force_threshold_n");
  p = {};
  p.force_lowpass_time_constant_s = -0.3;
  expect_rejected(p, kDt, "force_lowpass_time_constant_s");
  p = {};
  p.virtual_mass_kg.x() = std::nan("");
  expect_rejected(p, kDt, "virtual_mass_kg.x");
  expect_rejected(tc::AdmittanceParams{}, 0.0, "dt_s");
  EXPECT_NO_THROW(tc::Admittance(params_with(Vec3::Ones(), Vec3::Zero(), Vec3::Zero(), 0.0), kDt));
}
