// FNTSMC attitude controller (eq. att_error, sliding_surface, orient_cont_equ) with the
// boundary layer of ERRATA E12.
#include "tandem/control/attitude_controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace tc = tandem::control;
using tc::Vec3;

namespace {

const Vec3 kInertia(3.039, 0.051, 3.072);   // Table I, the default model
constexpr double kDrag = 55e-4;

// The paper's rotational model (eq. state_space_equ) with Euler rates as body rates.
Vec3 angular_accel(const Vec3& rate, const Vec3& u) {
  const Vec3& I = kInertia;
  return Vec3((-kDrag * rate.x() + (I.y() - I.z()) * rate.y() * rate.z() + u.x()) / I.x(),
              (-kDrag * rate.y() + (I.z() - I.x()) * rate.x() * rate.z() + u.y()) / I.y(),
              (-kDrag * rate.z() + (I.x() - I.y()) * rate.x() * rate.y() + u.z()) / I.z());
}

struct Rot {
  Vec3 att = Vec3::Zero();
  Vec3 rate = Vec3::Zero();
};

void rk4(Rot& s, const Vec3& u, double dt, int substeps) {
  const double h = dt / substeps;
  for (int i = 0; i < substeps; ++i) {
    const Vec3 a1 = s.rate, b1 = angular_accel(s.rate, u);
    const Vec3 a2 = s.rate + 0.5 * h * b1, b2 = angular_accel(a2, u);
    const Vec3 a3 = s.rate + 0.5 * h * b2, b3 = angular_accel(a3, u);
    const Vec3 a4 = s.rate + h * b3, b4 = angular_accel(a4, u);
    s.att += h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4);
    s.rate += h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4);
  }
}

tc::AttitudeControlParams with_layer(double phi_b) {
  tc::AttitudeControlParams p;
  p.boundary_layer_radps = phi_b;
  return p;
}

tc::FilteredCommand command(const Vec3& value, const Vec3& rate = Vec3::Zero(),
                            const Vec3& accel = Vec3::Zero()) {
  tc::FilteredCommand c;
  c.value = value;
  c.rate = rate;
  c.accel = accel;
  return c;
}

int sign_changes(const std::vector<double>& v) {
  int n = 0;
  for (std::size_t i = 1; i < v.size(); ++i)
    if ((v[i] > 0.0) != (v[i - 1] > 0.0)) ++n;
  return n;
}

}  // namespace

TEST(AttitudeController, ZeroErrorGivesZeroMoment) {
  for (double phi_b : {0.5, 0.0}) {
    const tc::AttitudeController ctrl(with_layer(phi_b), tc::VehicleParams{});
    const auto out = ctrl.compute(command(Vec3::Zero()), Vec3::Zero(), Vec3::Zero());
    EXPECT_EQ(out.moment_nm, Vec3::Zero());
    EXPECT_EQ(out.sliding_surface, Vec3::Zero());
    // Also away from level, when the attitude equals the command.
    const Vec3 att(0.1, -0.2, 0.3);
    const auto out2 = ctrl.compute(command(att), att, Vec3::Zero());
    EXPECT_EQ(out2.moment_nm, Vec3::Zero());
  }
}

// Hand-evaluated: E = (0.1, 0, 0), Ed = 0, defaults zeta_phi = 22, gamma = 5, eps = 2:
// S = 22 (0.1) + 5 (0.1)^2 = 2.25 (outside the 0.5 layer), U_m1 = I_x (85 S + 55).
TEST(AttitudeController, PositiveRollErrorGivesPositiveRollMoment) {
  const tc::AttitudeController ctrl(tc::AttitudeControlParams{}, tc::VehicleParams{});
  const auto out = ctrl.compute(command(Vec3(0.1, 0.0, 0.0)), Vec3::Zero(), Vec3::Zero());
  EXPECT_NEAR(out.attitude_error_rad.x(), 0.1, 1e-15);
  EXPECT_NEAR(out.sliding_surface.x(), 2.25, 1e-12);
  EXPECT_NEAR(out.moment_nm.x(), 3.039 * (85.0 * 2.25 + 55.0), 1e-9);
  EXPECT_EQ(out.moment_nm.y(), 0.0);
  EXPECT_EQ(out.moment_nm.z(), 0.0);

  // Measured attitude past the command: negative error, negative moment (odd in E).
  const auto neg = ctrl.compute(command(Vec3::Zero()), Vec3(0.1, 0.0, 0.0), Vec3::Zero());
  EXPECT_NEAR(neg.moment_nm.x(), -out.moment_nm.x(), 1e-9);
  // Pitch and yaw have the same sign convention.
  const auto py = ctrl.compute(command(Vec3(0.0, 0.05, -0.05)), Vec3::Zero(), Vec3::Zero());
  EXPECT_GT(py.moment_nm.y(), 0.0);
  EXPECT_LT(py.moment_nm.z(), 0.0);
}

// With E = 0 and Ed = r: S = r, and U = I ((zeta + kappa1) r + kappa2 sat(r / Phi_b)).
TEST(AttitudeController, BoundaryLayerIsLinearInsideAndSaturatedOutside) {
  const tc::AttitudeController ctrl(with_layer(0.5), tc::VehicleParams{});
  auto roll_moment = [&](double r) {
    return ctrl.compute(command(Vec3::Zero(), Vec3(r, 0.0, 0.0)), Vec3::Zero(), Vec3::Zero())
        .moment_nm.x();
  };
  const double inside_slope = 3.039 * (22.0 + 85.0 + 55.0 / 0.5);
  EXPECT_NEAR(roll_moment(0.1), inside_slope * 0.1, 1e-9);
  EXPECT_NEAR(roll_moment(0.2), 2.0 * roll_moment(0.1), 1e-9);
  EXPECT_NEAR(roll_moment(-0.3), -3.0 * roll_moment(0.1), 1e-9);
  // Outside, only the kappa1 and zeta parts keep growing.
  EXPECT_NEAR(roll_moment(1.0), 3.039 * ((22.0 + 85.0) * 1.0 + 55.0), 1e-9);
  EXPECT_NEAR(roll_moment(1.0) - roll_moment(0.8), 3.039 * (22.0 + 85.0) * 0.2, 1e-9);
  // Continuous at the edge of the layer.
  EXPECT_NEAR(roll_moment(0.5 + 1e-9), roll_moment(0.5 - 1e-9), 1e-6);
}

TEST(AttitudeController, ZeroBoundaryLayerIsTheSignFunction) {
  const tc::AttitudeController ctrl(with_layer(0.0), tc::VehicleParams{});
  auto pitch_moment = [&](double r) {
    return ctrl.compute(command(Vec3::Zero(), Vec3(0.0, r, 0.0)), Vec3::Zero(), Vec3::Zero())
        .moment_nm.y();
  };
  // zeta_theta = 30: U_m2 = I_y ((30 + 85) r + 55 sgn r).
  EXPECT_NEAR(pitch_moment(1e-6), 0.051 * (115.0 * 1e-6 + 55.0), 1e-12);
  EXPECT_NEAR(pitch_moment(-1e-6), -0.051 * (115.0 * 1e-6 + 55.0), 1e-12);
  EXPECT_NEAR(pitch_moment(0.3), 0.051 * (115.0 * 0.3 + 55.0), 1e-12);
  EXPECT_EQ(pitch_moment(0.0), 0.0);
  // A very thin layer approaches it.
  const tc::AttitudeController thin(with_layer(1e-12), tc::VehicleParams{});
  const double thin_moment =
      thin.compute(command(Vec3::Zero(), Vec3(0.0, 0.3, 0.0)), Vec3::Zero(), Vec3::Zero()).moment_nm.y();
  EXPECT_NEAR(thin_moment, pitch_moment(0.3), 1e-12);
}

// With the command rates equal to the measured rates and no error, S = 0 and the moment only
// cancels drag and gyroscopic coupling: the plant's angular acceleration equals the commanded one.
TEST(AttitudeController, CancelsDragAndGyroscopicTerms) {
  const tc::AttitudeController ctrl(tc::AttitudeControlParams{}, tc::VehicleParams{});
  const Vec3 att(0.05, -0.1, 0.2);
  const Vec3 rates(0.7, -1.3, 2.1);
  const Vec3 accel(0.4, -2.0, 1.0);
  const auto out = ctrl.compute(command(att, rates, accel), att, rates);
  EXPECT_EQ(out.sliding_surface, Vec3::Zero());
  const Vec3 achieved = angular_accel(rates, out.moment_nm);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(achieved[a], accel[a], 1e-12);
}

// On the model the closed loop obeys S' = -kappa1 S - kappa2 sat(S / Phi_b) (eq. vsdot_f); checked
// by a finite difference of S along a finely integrated trajectory, for several epsilon.
TEST(AttitudeController, SlidingSurfaceFollowsTheReachingLaw) {
  for (double eps : {1.0, 1.5, 2.0}) {
    tc::AttitudeControlParams p;
    p.epsilon = eps;
    const tc::AttitudeController ctrl(p, tc::VehicleParams{});
    const tc::FilteredCommand cmd = command(Vec3(0.1, -0.05, 0.02));
    Rot s;
    s.att = Vec3(-0.02, 0.03, -0.01);
    s.rate = Vec3(0.3, -0.2, 0.5);
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      const auto out = ctrl.compute(cmd, s.att, s.rate);
      rk4(s, out.moment_nm, h, 1);
      const auto next = ctrl.compute(cmd, s.att, s.rate);
      for (int a = 0; a < 3; ++a) {
        const double S = out.sliding_surface[a];
        const double expected = -p.kappa1 * S - p.kappa2 * std::clamp(S / 0.5, -1.0, 1.0);
        const double fd = (next.sliding_surface[a] - S) / h;
        EXPECT_NEAR(fd, expected, 1e-3 * std::max(1.0, std::abs(expected)))
            << "eps " << eps << " axis " << a;
      }
    }
  }
}

// Closing the loop on the paper's rotational model at 1 kHz: a 0.2 rad error on every axis is
// below 1e-3 rad within 1 s, and the sliding surface has reached zero.
TEST(AttitudeController, ClosedLoopConvergesWithinOneSecond) {
  const tc::AttitudeController ctrl(tc::AttitudeControlParams{}, tc::VehicleParams{});
  const tc::FilteredCommand cmd = command(Vec3(0.2, -0.2, 0.2));
  Rot s;
  double max_abs_s_late = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const auto out = ctrl.compute(cmd, s.att, s.rate);
    if (k >= 900) max_abs_s_late = std::max(max_abs_s_late, out.sliding_surface.cwiseAbs().maxCoeff());
    rk4(s, out.moment_nm, 1e-3, 2);
  }
  const Vec3 err = cmd.value - s.att;
  EXPECT_LT(err.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(s.rate.cwiseAbs().maxCoeff(), 1e-2);
  EXPECT_LT(max_abs_s_late, 1e-6);
}

// ERRATA E12: with Phi_b = 0 the discrete sgn(S) flips every period once S is near zero, so the
// roll moment chatters with an amplitude of about I_x kappa2 = 167 N m at the loop rate. The
// default boundary layer (0.5 rad/s) gives a smooth, small moment instead.
TEST(AttitudeController, PureSignChattersAndBoundaryLayerDoesNot) {
  auto run = [](double phi_b, std::vector<double>& late_roll_moment) {
    const tc::AttitudeController ctrl(with_layer(phi_b), tc::VehicleParams{});
    const tc::FilteredCommand cmd = command(Vec3(0.2, 0.0, 0.0));
    Rot s;
    for (int k = 0; k < 1000; ++k) {
      const auto out = ctrl.compute(cmd, s.att, s.rate);
      if (k >= 500) late_roll_moment.push_back(out.moment_nm.x());
      rk4(s, out.moment_nm, 1e-3, 2);
    }
  };
  std::vector<double> sgn, layer;
  run(0.0, sgn);
  run(0.5, layer);
  auto peak = [](const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
  };
  EXPECT_GT(sign_changes(sgn), 250);     // of 500 periods
  EXPECT_GT(peak(sgn), 100.0);
  EXPECT_LE(sign_changes(layer), 1);
  EXPECT_LT(peak(layer), 1.0);
}

TEST(AttitudeController, UsesTheModelInertia) {
  tc::VehicleParams model;
  model.inertia_kgm2 = Vec3(1.0, 2.0, 4.0);
  const tc::AttitudeController ctrl(tc::AttitudeControlParams{}, model);
  const tc::AttitudeController dflt(tc::AttitudeControlParams{}, tc::VehicleParams{});
  const auto a = ctrl.compute(command(Vec3(0.1, 0.1, 0.1)), Vec3::Zero(), Vec3::Zero());
  const auto b = dflt.compute(command(Vec3(0.1, 0.1, 0.1)), Vec3::Zero(), Vec3::Zero());
  EXPECT_NEAR(a.moment_nm.x() / b.moment_nm.x(), 1.0 / 3.039, 1e-12);
  EXPECT_NEAR(a.moment_nm.z() / b.moment_nm.z(), 4.0 / 3.072, 1e-12);
}

namespace {
void expect_rejected(const tc::AttitudeControlParams& p, const std::string& name) {
  try {
    tc::AttitudeController c(p, tc::VehicleParams{});
    ADD_FAILURE() << "no exception for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(AttitudeController, RejectsInvalidParameters) {
  tc::AttitudeControlParams p;
  p.epsilon = 0.9;
  expect_rejected(p, "epsilon");
  p = {};
  p.gamma = 0.0;
  expect_rejected(p, "gamma");
  p = {};
  p.zeta.y() = 0.0;
  expect_rejected(p, "zeta.y");
  p = {};
  p.kappa1 = -1.0;
  expect_rejected(p, "kappa1");
  p = {};
  p.kappa2 = 0.0;
  expect_rejected(p, "kappa2");
  p = {};
  p.boundary_layer_radps = -0.1;
  expect_rejected(p, "boundary_layer_radps");
  EXPECT_NO_THROW(tc::AttitudeController(with_layer(0.0), tc::VehicleParams{}));
}

// Saturation-aware: the moments stay within the given limit (the allocation's achievable set),
// and without the option the paper's unbounded moment is returned.
TEST(AttitudeController, SaturationAwareMomentsStayWithinTheLimit) {
  tandem::control::AttitudeControlParams p;
  const tandem::control::VehicleParams model{};
  tandem::control::FilteredCommand cmd;
  cmd.value = tandem::control::Vec3(0.3, -0.3, 0.0);
  const tandem::control::Vec3 limit(5.0, 1.0, 0.2);
  const auto aware = tandem::control::AttitudeController(p, model).compute(cmd, tandem::control::Vec3::Zero(), tandem::control::Vec3::Zero(), limit);
  EXPECT_TRUE(aware.saturated);
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(aware.moment_nm[i]), limit[i]);
  p.saturation_aware = false;
  const auto paper = tandem::control::AttitudeController(p, model).compute(cmd, tandem::control::Vec3::Zero(), tandem::control::Vec3::Zero(), limit);
  EXPECT_FALSE(paper.saturated);
  EXPECT_GT(std::abs(paper.moment_nm.x()), limit.x());
}
