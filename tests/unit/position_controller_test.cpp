// Adaptive backstepping position controller (eq. pos_error ... equ_des_orient, adaptation_law)
// with ERRATA E1, E2, E3 and E5.
#include "tandem/control/position_controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tc = tandem::control;
using tc::Vec3;

namespace {

constexpr double kG = 9.81;

tc::PositionControlParams fixed_gain_params() {
  tc::PositionControlParams p;
  p.adaptation_enabled = false;
  return p;
}

tc::PositionReference hold_at(const Vec3& x) {
  tc::PositionReference r;
  r.position_m = x;
  return r;
}

// Thrust direction of R = Rz(psi) Ry(theta) Rx(phi) applied to body z.
Vec3 thrust_direction(const Vec3& att) {
  const double cf = std::cos(att.x()), sf = std::sin(att.x());
  const double ct = std::cos(att.y()), st = std::sin(att.y());
  const double cp = std::cos(att.z()), sp = std::sin(att.z());
  return Vec3(cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct);
}

// Point mass pushed by U_th along the commanded attitude (attitude assumed perfectly tracked):
// x'' = R(att) e_z U / m - g e_z - k_dl x' / m. RK4 over dt with the controller output held.
struct PointMass {
  Vec3 x = Vec3::Zero();
  Vec3 v = Vec3::Zero();
};

void integrate(PointMass& s, const Vec3& thrust_vector_n, double mass, double drag, double dt,
               int substeps) {
  const double h = dt / substeps;
  auto acc = [&](const Vec3& v) {
    return Vec3(thrust_vector_n / mass - Vec3(0.0, 0.0, kG) - drag * v / mass);
  };
  for (int i = 0; i < substeps; ++i) {
    const Vec3 k1x = s.v, k1v = acc(s.v);
    const Vec3 k2x = s.v + 0.5 * h * k1v, k2v = acc(k2x);
    const Vec3 k3x = s.v + 0.5 * h * k2v, k3v = acc(k3x);
    const Vec3 k4x = s.v + h * k3v, k4v = acc(k4x);
    s.x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    s.v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
}

}  // namespace

TEST(PositionController, HoverGivesWeightAndZeroTilt) {
  const tc::VehicleParams model;   // m_s = 2 * 1.4 + 0.45 = 3.25 kg
  const tc::PositionController ctrl(tc::PositionControlParams{}, model, 1e-3);
  const Vec3 x(0.3, -0.7, 1.5);
  const tc::PositionControlOutput out = ctrl.compute(hold_at(x), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_NEAR(out.thrust_n, 3.25 * kG, 1e-12);
  EXPECT_EQ(out.attitude_des_rad, Vec3::Zero());
  EXPECT_EQ(out.position_error_m, Vec3::Zero());
  EXPECT_EQ(out.velocity_error_mps, Vec3::Zero());
  EXPECT_EQ(out.virtual_control_mps2, Vec3::Zero());
}

TEST(PositionController, HoverWithDesiredYaw) {
  tc::PositionControlParams p;
  p.yaw_des_rad = 0.7;
  const tc::PositionController ctrl(p, tc::VehicleParams{}, 1e-3);
  const Vec3 x(0.0, 0.0, 1.5);
  const auto out = ctrl.compute(hold_at(x), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_NEAR(out.thrust_n, 3.25 * kG, 1e-12);
  EXPECT_DOUBLE_EQ(out.attitude_des_rad.z(), 0.7);
  EXPECT_NEAR(out.attitude_des_rad.x(), 0.0, 1e-15);
  EXPECT_NEAR(out.attitude_des_rad.y(), 0.0, 1e-15);
}

// Hand-evaluated eq. designed_virtual_cont_equ for K_p = (18, 9, 18), K_v hat = 2.
TEST(PositionController, VirtualControlByHand) {
  const tc::VehicleParams model;
  tc::PositionControlParams p = fixed_gain_params();
  const tc::PositionController ctrl(p, model, 1e-3);
  // E_p = (0.1, -0.2, 0.05), no velocity: E_v = K_p E_p, u = K_v E_v - E_p.
  auto out = ctrl.compute(hold_at(Vec3(0.1, -0.2, 1.55)), Vec3(0.0, 0.0, 1.5), Vec3::Zero(),
                          ctrl.initial_state());
  EXPECT_NEAR(out.velocity_error_mps.x(), 1.8, 1e-12);
  EXPECT_NEAR(out.velocity_error_mps.y(), -1.8, 1e-12);
  EXPECT_NEAR(out.velocity_error_mps.z(), 0.9, 1e-12);
  EXPECT_NEAR(out.virtual_control_mps2.x(), 3.6 - 0.1, 1e-12);
  EXPECT_NEAR(out.virtual_control_mps2.y(), -3.6 + 0.2, 1e-12);
  EXPECT_NEAR(out.virtual_control_mps2.z(), 1.8 - 0.05, 1e-12);

  // Textbook sign (E2, ep_sign = +1): u = K_v E_v + E_p.
  p.ep_sign = 1.0;
  const tc::PositionController textbook(p, model, 1e-3);
  out = textbook.compute(hold_at(Vec3(0.1, -0.2, 1.55)), Vec3(0.0, 0.0, 1.5), Vec3::Zero(),
                         textbook.initial_state());
  EXPECT_NEAR(out.virtual_control_mps2.x(), 3.6 + 0.1, 1e-12);
  EXPECT_NEAR(out.virtual_control_mps2.y(), -3.6 - 0.2, 1e-12);

  // On the reference but moving at v = (0.5, 0, 0) with reference accel (0, 0, 0.3):
  // E_v = Ed_p = -0.5, u_x = 2 (-0.5) + 18 (-0.5) + k_dl 0.5 / m (drag compensation, -Q_p).
  tc::PositionReference ref = hold_at(Vec3(0.0, 0.0, 1.5));
  ref.accel_mps2 = Vec3(0.0, 0.0, 0.3);
  out = ctrl.compute(ref, Vec3(0.0, 0.0, 1.5), Vec3(0.5, 0.0, 0.0), ctrl.initial_state());
  EXPECT_NEAR(out.virtual_control_mps2.x(), -10.0 + 55e-4 * 0.5 / 3.25, 1e-12);
  EXPECT_NEAR(out.virtual_control_mps2.z(), 0.3, 1e-12);
}

// eq. equ_des_orient with E1 inverts the thrust direction of R = Rz Ry Rx exactly:
// R(phi_d, theta_d, psi_d) e_z U_th / m - g e_z = U_v, for any yaw.
TEST(PositionController, DesiredAttitudeAndThrustReproduceVirtualControl) {
  const tc::VehicleParams model;
  for (double yaw : {0.0, 0.4, -2.0}) {
    tc::PositionControlParams p = fixed_gain_params();
    p.yaw_des_rad = yaw;
    const tc::PositionController ctrl(p, model, 1e-3);
    const tc::PositionReference ref = hold_at(Vec3(0.12, -0.08, 1.6));
    const auto out = ctrl.compute(ref, Vec3(0.0, 0.0, 1.5), Vec3(0.1, 0.05, -0.2),
                                  ctrl.initial_state());
    const Vec3 acc = thrust_direction(out.attitude_des_rad) * out.thrust_n / 3.25 - Vec3(0, 0, kG);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(acc[a], out.virtual_control_mps2[a], 1e-12) << yaw;
    EXPECT_GT(out.virtual_control_mps2.norm(), 1.0);
  }
}

// Against the paper's plant (eq. state_space_equ, psi = 0): x'' has +sin(theta) U, y'' has
// -sin(phi) cos(theta) U. A reference ahead in +x needs theta_d > 0, one in +y needs phi_d < 0.
TEST(PositionController, SignConventionsMatchThePlant) {
  const tc::PositionController ctrl(fixed_gain_params(), tc::VehicleParams{}, 1e-3);
  const Vec3 x(0.0, 0.0, 1.5);
  const auto fwd = ctrl.compute(hold_at(x + Vec3(0.2, 0, 0)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_GT(fwd.virtual_control_mps2.x(), 0.0);
  EXPECT_GT(fwd.attitude_des_rad.y(), 0.0);
  EXPECT_NEAR(fwd.attitude_des_rad.x(), 0.0, 1e-15);
  EXPECT_GT(std::sin(fwd.attitude_des_rad.y()) * fwd.thrust_n, 0.0);

  const auto left = ctrl.compute(hold_at(x + Vec3(0, 0.2, 0)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_GT(left.virtual_control_mps2.y(), 0.0);
  EXPECT_LT(left.attitude_des_rad.x(), 0.0);
  EXPECT_NEAR(left.attitude_des_rad.y(), 0.0, 1e-15);
  EXPECT_GT(-std::sin(left.attitude_des_rad.x()) * std::cos(left.attitude_des_rad.y()) * left.thrust_n,
            0.0);

  const auto up = ctrl.compute(hold_at(x + Vec3(0, 0, 0.2)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_GT(up.thrust_n, 3.25 * kG);
  const auto down = ctrl.compute(hold_at(x - Vec3(0, 0, 0.2)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_LT(down.thrust_n, 3.25 * kG);
}

// Closed loop with a perfect model and fixed gains: each axis obeys
// e'' + (kv + kp) e' + (kv kp + ep_sign) e = 0 (e = E_p). A small step is compared with the
// analytic solution for e(0) = e0, e'(0) = 0.
TEST(PositionController, ClosedLoopMatchesLinearErrorDynamics) {
  const tc::VehicleParams model;
  for (double ep_sign : {-1.0, 1.0}) {
    tc::PositionControlParams p = fixed_gain_params();
    p.ep_sign = ep_sign;
    const double dt = 1e-4;
    const tc::PositionController ctrl(p, model, dt);
    const auto state = ctrl.initial_state();
    const Vec3 target(0.1, -0.05, 1.6);
    PointMass pm;
    pm.x = Vec3(0.0, 0.0, 1.5);
    const Vec3 e0 = target - pm.x;
    double worst = 0.0;
    for (int k = 0; k <= 30000; ++k) {
      const double t = k * dt;
      for (int a = 0; a < 3; ++a) {
        const double kp = p.kp[a], kv = p.kv_initial[a];
        const double b1 = kv + kp, b0 = kv * kp + ep_sign;
        const double disc = std::sqrt(b1 * b1 - 4.0 * b0);   // overdamped for these gains
        const double r1 = (-b1 + disc) / 2.0, r2 = (-b1 - disc) / 2.0;
        const double e = e0[a] * (r2 * std::exp(r1 * t) - r1 * std::exp(r2 * t)) / (r2 - r1);
        worst = std::max(worst, std::abs((target[a] - pm.x[a]) - e) / std::abs(e0[a]));
      }
      const auto out = ctrl.compute(hold_at(target), pm.x, pm.v, state);
      integrate(pm, thrust_direction(out.attitude_des_rad) * out.thrust_n, 3.25,
                model.linear_drag_nspm, dt, 1);
    }
    EXPECT_LT(worst, 1e-3) << "ep_sign " << ep_sign;
    // After 3 s the slow pole (about -1.94 for ep_sign = -1) has left 0.3 % of the step.
    EXPECT_LT(std::abs(target.z() - pm.x.z()), 0.01 * std::abs(e0.z()));
  }
}

// A payload heavier than the model believes: at rest U_th = m g, so m_hat (u_vz + g) = m g and
// u_vz = (kp kv - 1) e, giving e_z = g (m / m_hat - 1) / (kp3 kv3 - 1) without adaptation.
TEST(PositionController, ModelMismatchSteadyStateError) {
  const tc::VehicleParams model;       // m_hat = 3.25 kg
  const double plant_mass = 3.25 * 1.2;
  const tc::PositionController ctrl(fixed_gain_params(), model, 1e-3);
  const auto state = ctrl.initial_state();
  PointMass pm;
  pm.x = Vec3(0.0, 0.0, 1.5);
  for (int k = 0; k < 30000; ++k) {
    const auto out = ctrl.compute(hold_at(Vec3(0.0, 0.0, 1.5)), pm.x, pm.v, state);
    integrate(pm, Vec3(0.0, 0.0, out.thrust_n), plant_mass, model.linear_drag_nspm, 1e-3, 2);
  }
  const double expected = kG * (plant_mass / 3.25 - 1.0) / (18.0 * 2.0 - 1.0);
  const double e_z = 1.5 - pm.x.z();
  EXPECT_NEAR(e_z, expected, 0.01 * expected);

  // With adaptation K_v hat grows while E_v != 0 and the error becomes smaller.
  tc::PositionControlParams adaptive;
  const tc::PositionController actrl(adaptive, model, 1e-3);
  auto astate = actrl.initial_state();
  PointMass apm;
  apm.x = Vec3(0.0, 0.0, 1.5);
  for (int k = 0; k < 30000; ++k) {
    const auto out = actrl.compute(hold_at(Vec3(0.0, 0.0, 1.5)), apm.x, apm.v, astate);
    actrl.adapt(astate, out);
    integrate(apm, Vec3(0.0, 0.0, out.thrust_n), plant_mass, model.linear_drag_nspm, 1e-3, 2);
  }
  EXPECT_GT(astate.kv_hat.z(), 2.0);
  EXPECT_LT(std::abs(1.5 - apm.x.z()), 0.9 * e_z);
}

TEST(PositionController, VerticalGuardKeepsThrustUp) {
  const tc::PositionController ctrl(fixed_gain_params(), tc::VehicleParams{}, 1e-3);
  // 10 m above the reference: the raw u_vz is far below -g.
  const auto out = ctrl.compute(hold_at(Vec3(0.0, 0.0, 1.0)), Vec3(0.0, 0.0, 11.0), Vec3::Zero(),
                                ctrl.initial_state());
  EXPECT_NEAR(out.virtual_control_mps2.z() + kG, 0.2 * kG, 1e-12);
  EXPECT_NEAR(out.thrust_n, 3.25 * 0.2 * kG, 1e-12);
  EXPECT_EQ(out.attitude_des_rad.x(), 0.0);
  EXPECT_EQ(out.attitude_des_rad.y(), 0.0);

  // Combined with a sideways demand the attitude still points the right way (no flip).
  const auto side = ctrl.compute(hold_at(Vec3(0.05, 0.0, 1.0)), Vec3(0.0, 0.0, 11.0), Vec3::Zero(),
                                 ctrl.initial_state());
  EXPECT_GT(side.attitude_des_rad.y(), 0.0);
}

TEST(PositionController, TiltIsClamped) {
  tc::PositionControlParams p = fixed_gain_params();
  p.max_tilt_rad = 0.5;
  const tc::PositionController ctrl(p, tc::VehicleParams{}, 1e-3);
  const Vec3 x(0.0, 0.0, 1.5);
  auto out = ctrl.compute(hold_at(x + Vec3(100.0, 0, 0)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_DOUBLE_EQ(out.attitude_des_rad.y(), 0.5);
  out = ctrl.compute(hold_at(x - Vec3(100.0, 0, 0)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_DOUBLE_EQ(out.attitude_des_rad.y(), -0.5);
  out = ctrl.compute(hold_at(x + Vec3(0, 100.0, 0)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_DOUBLE_EQ(out.attitude_des_rad.x(), -0.5);
  out = ctrl.compute(hold_at(x - Vec3(0, 100.0, 0)), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_DOUBLE_EQ(out.attitude_des_rad.x(), 0.5);
  // Default clamp is 20 degrees (below the watchdog's 25; E5 says 45).
  const tc::PositionController dflt(fixed_gain_params(), tc::VehicleParams{}, 1e-3);
  out = dflt.compute(hold_at(x + Vec3(100.0, 0, 0)), x, Vec3::Zero(), dflt.initial_state());
  EXPECT_DOUBLE_EQ(out.attitude_des_rad.y(), 20.0 * tc::kPi / 180.0);
  EXPECT_TRUE(out.saturated);
  // The clamped tilt's thrust keeps the asked vertical acceleration: m (u_z + g) / (cos phi cos theta).
  const tc::VehicleParams v{};
  EXPECT_NEAR(out.thrust_n * std::cos(out.attitude_des_rad.x()) * std::cos(out.attitude_des_rad.y()),
              v.total_mass_kg() * (out.virtual_control_mps2.z() + v.gravity_mps2), 1e-9);
}

TEST(PositionController, AdaptationLawAndBound) {
  tc::PositionControlParams p;
  p.kv_initial = Vec3(2.0, 3.0, 4.0);
  p.kv_max.reset();
  p.adaptation_law = tc::AdaptationLaw::paper;   // the law itself, also on a saturated output
  const double dt = 1e-3;
  const tc::PositionController ctrl(p, tc::VehicleParams{}, dt);
  auto state = ctrl.initial_state();
  EXPECT_EQ(state.kv_hat, Vec3(2.0, 3.0, 4.0));
  // E_p = (0.1, 0.2, -0.3), no velocity: E_v = K_p E_p = (1.8, 1.8, -5.4).
  const Vec3 x(0.0, 0.0, 1.5);
  const auto out = ctrl.compute(hold_at(x + Vec3(0.1, 0.2, -0.3)), x, Vec3::Zero(), state);
  ctrl.adapt(state, out);
  EXPECT_NEAR(state.kv_hat.x(), 2.0 + dt * 0.4 * 1.8 * 1.8, 1e-12);
  EXPECT_NEAR(state.kv_hat.y(), 3.0 + dt * 0.4 * 1.8 * 1.8, 1e-12);
  EXPECT_NEAR(state.kv_hat.z(), 4.0 + dt * 0.4 * 5.4 * 5.4, 1e-12);

  p.kv_max = Vec3(2.0005, 100.0, 4.001);
  const tc::PositionController bounded(p, tc::VehicleParams{}, dt);
  auto bstate = bounded.initial_state();
  for (int i = 0; i < 10; ++i) bounded.adapt(bstate, out);
  EXPECT_DOUBLE_EQ(bstate.kv_hat.x(), 2.0005);
  EXPECT_NEAR(bstate.kv_hat.y(), 3.0 + 10 * dt * 0.4 * 1.8 * 1.8, 1e-12);
  EXPECT_DOUBLE_EQ(bstate.kv_hat.z(), 4.001);

  p.kv_max.reset();
  p.adaptation_enabled = false;
  const tc::PositionController frozen(p, tc::VehicleParams{}, dt);
  auto fstate = frozen.initial_state();
  frozen.adapt(fstate, out);
  EXPECT_EQ(fstate.kv_hat, Vec3(2.0, 3.0, 4.0));
}

TEST(PositionController, UsesTheGivenModel) {
  tc::VehicleParams model;
  model.payload_mass_kg = 1.0;      // m_s = 3.8 kg
  model.gravity_mps2 = 9.0;
  const tc::PositionController ctrl(tc::PositionControlParams{}, model, 1e-3);
  const Vec3 x(0.0, 0.0, 1.0);
  const auto out = ctrl.compute(hold_at(x), x, Vec3::Zero(), ctrl.initial_state());
  EXPECT_NEAR(out.thrust_n, 3.8 * 9.0, 1e-12);
}

namespace {
void expect_rejected(const tc::PositionControlParams& p, double dt, const std::string& name) {
  try {
    tc::PositionController c(p, tc::VehicleParams{}, dt);
    ADD_FAILURE() << "no exception for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(PositionController, RejectsInvalidParameters) {
  tc::PositionControlParams p;
  p.kp.z() = 0.0;
  expect_rejected(p, 1e-3, "kp.z");
  p = {};
  p.kv_initial.x() = -1.0;
  expect_rejected(p, 1e-3, "kv_initial.x");
  p = {};
  p.beta.y() = -0.1;
  expect_rejected(p, 1e-3, "beta.y");
  p = {};
  p.ep_sign = 0.5;
  expect_rejected(p, 1e-3, "ep_sign");
  p = {};
  p.kv_max = Vec3(1.0, 5.0, 5.0);
  expect_rejected(p, 1e-3, "kv_max.x");
  p = {};
  p.min_vertical_accel_g = 0.0;
  expect_rejected(p, 1e-3, "min_vertical_accel_g");
  p = {};
  p.max_tilt_rad = tc::kPi / 2.0;
  expect_rejected(p, 1e-3, "max_tilt_rad");
  expect_rejected(tc::PositionControlParams{}, 0.0, "dt_s");
}

// A controller taking over a flying vehicle: with the reference acceleration from
// accel_for_attitude and zero error, compute() asks for exactly the attitude the vehicle has.
TEST(PositionController, AccelForAttitudeInvertsTheDesiredAttitude) {
  for (const double yaw : {0.0, 0.7, -2.0}) {
    tc::PositionControlParams p;
    p.yaw_des_rad = yaw;
    p.max_tilt_rad = 0.7;   // the attitudes below stay inside the tilt limit
    const tc::PositionController ctrl(p, tc::VehicleParams{}, 1e-3);
    for (const Vec3 attitude : {Vec3(0.0, 0.0, 0.0), Vec3(0.0, 0.084, 0.0), Vec3(-0.12, 0.2, 0.0), Vec3(0.3, -0.25, 0.0)}) {
      const Vec3 x(0.3, -0.7, 1.5), v(0.8, -0.2, 0.1);
      tc::PositionReference r = hold_at(x);
      r.velocity_mps = v;
      r.accel_mps2 = ctrl.accel_for_attitude(attitude, v, -0.4);
      EXPECT_NEAR(r.accel_mps2.z(), -0.4, 1e-12);
      const auto out = ctrl.compute(r, x, v, ctrl.initial_state());
      EXPECT_NEAR(out.attitude_des_rad.x(), attitude.x(), 1e-12) << "yaw " << yaw;
      EXPECT_NEAR(out.attitude_des_rad.y(), attitude.y(), 1e-12) << "yaw " << yaw;
    }
  }
  // Level attitude at rest: no horizontal acceleration, whatever the vertical one.
  const tc::PositionController ctrl(tc::PositionControlParams{}, tc::VehicleParams{}, 1e-3);
  const Vec3 a = ctrl.accel_for_attitude(Vec3::Zero(), Vec3::Zero(), 1.0);
  EXPECT_NEAR(a.x(), 0.0, 1e-15);
  EXPECT_NEAR(a.y(), 0.0, 1e-15);
  // A pitch forward accelerates forward (+x for theta > 0, as the plant's sign convention).
  EXPECT_GT(ctrl.accel_for_attitude(Vec3(0.0, 0.1, 0.0), Vec3::Zero(), 0.0).x(), 0.0);
}

// The robust law (E3 revised): no adaptation on a saturated output or while the command filter
// limits; projection onto kv_max by default; the thrust stays within the given range.
TEST(PositionController, RobustAdaptationFreezesWhenSaturatedAndIsBounded) {
  tc::PositionControlParams p;
  ASSERT_EQ(p.adaptation_law, tc::AdaptationLaw::robust);
  ASSERT_TRUE(p.kv_max.has_value());
  const double dt = 1e-3;
  const tc::ThrustRange range{1.6, 64.0};
  const tc::PositionController ctrl(p, tc::VehicleParams{}, dt, range);
  const Vec3 x(0.0, 0.0, 1.5);
  auto state = ctrl.initial_state();
  const auto far = ctrl.compute(hold_at(x + Vec3(100.0, 0.0, 50.0)), x, Vec3::Zero(), state);
  EXPECT_TRUE(far.saturated);
  EXPECT_LE(far.thrust_n, 64.0);
  ctrl.adapt(state, far);
  EXPECT_EQ(state.kv_hat, p.kv_initial);
  const auto near = ctrl.compute(hold_at(x + Vec3(0.1, 0.0, 0.0)), x, Vec3::Zero(), state);
  ASSERT_FALSE(near.saturated);
  ctrl.adapt(state, near, /*limited=*/true);
  EXPECT_EQ(state.kv_hat, p.kv_initial);
  for (int i = 0; i < 200000; ++i) ctrl.adapt(state, near);
  EXPECT_DOUBLE_EQ(state.kv_hat.x(), (*p.kv_max).x());
  // The paper's law integrates the saturated output too.
  p.adaptation_law = tc::AdaptationLaw::paper;
  p.kv_max.reset();
  const tc::PositionController paper(p, tc::VehicleParams{}, dt, range);
  auto pstate = paper.initial_state();
  paper.adapt(pstate, far);
  EXPECT_GT(pstate.kv_hat.x(), p.kv_initial.x());
}

// Command-filter compensation: zero stays zero without an unachieved command; a persistent
// unachieved acceleration settles at xi = -delta / w^2.
TEST(PositionController, CompensationIsTheErrorTheLimitsCause) {
  const tc::PositionControlParams p;
  const double dt = 1e-3;
  const tc::PositionController ctrl(p, tc::VehicleParams{}, dt);
  auto state = ctrl.initial_state();
  ctrl.compensate(state, Vec3::Zero());
  EXPECT_TRUE(state.compensation_position_m.isZero());
  const Vec3 delta(1.0, -2.0, 0.0);
  for (int i = 0; i < 20000; ++i) ctrl.compensate(state, delta);
  const double w2 = p.compensation_natural_freq_radps * p.compensation_natural_freq_radps;
  for (int i = 0; i < 80000; ++i) ctrl.compensate(state, delta);
  for (int a = 0; a < 2; ++a) EXPECT_NEAR(state.compensation_position_m[a], -delta[a] / w2, 1e-3) << a;
}
