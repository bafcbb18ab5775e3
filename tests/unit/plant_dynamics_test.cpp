#include "tandem/control/plant_dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace tc = tandem::control;

namespace {

constexpr tc::PlantModel kModels[] = {tc::PlantModel::paper, tc::PlantModel::rigid_body};

tc::VehicleParams no_drag() {
  tc::VehicleParams v{};
  v.linear_drag_nspm = 0.0;
  v.angular_drag_nmsprad = 0.0;
  return v;
}

tc::RigidBodyState airborne_at(double z) {
  tc::RigidBodyState s{};
  s.position_m = tc::Vec3(0.0, 0.0, z);
  s.on_ground = false;
  return s;
}

void run(const tc::PlantDynamics& plant, tc::RigidBodyState& s, const tc::PlantInput& in,
         double dt, int steps, int substeps = 2) {
  for (int k = 0; k < steps; ++k) plant.step(s, in, dt, substeps);
}

Eigen::Matrix3d rot_zyx(const tc::Vec3& a) {
  const double cf = std::cos(a.x()), sf = std::sin(a.x());
  const double ct = std::cos(a.y()), st = std::sin(a.y());
  const double cp = std::cos(a.z()), sp = std::sin(a.z());
  Eigen::Matrix3d Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, cf, -sf, 0, sf, cf;
  Ry << ct, 0, st, 0, 1, 0, -st, 0, ct;
  Rz << cp, -sp, 0, sp, cp, 0, 0, 0, 1;
  return Rz * Ry * Rx;
}

}  // namespace

TEST(PlantDynamics, DerivedInertiaEqualsTableOne) {
  tc::VehicleParams v{};
  v.inertia_kgm2.reset();
  const tc::Vec3 I = v.total_inertia_kgm2();
  EXPECT_NEAR(I.x(), 3.039, 1e-9);
  EXPECT_NEAR(I.y(), 0.051, 1e-9);
  EXPECT_NEAR(I.z(), 3.072, 1e-9);
  // The plant uses it: a unit moment gives angular acceleration 1 / I per axis.
  v.angular_drag_nmsprad = 0.0;
  const tc::PlantDynamics plant(v, tc::PlantModel::rigid_body);
  tc::PlantInput in{};
  in.moment_nm = tc::Vec3(1.0, 1.0, 1.0);
  const tc::StateDerivative d = plant.derivative(airborne_at(2.0), in);
  EXPECT_NEAR(d.angular_accel_radps2.x(), 1.0 / 3.039, 1e-9);
  EXPECT_NEAR(d.angular_accel_radps2.y(), 1.0 / 0.051, 1e-9);
  EXPECT_NEAR(d.angular_accel_radps2.z(), 1.0 / 3.072, 1e-9);
}

TEST(PlantDynamics, FreeFallMatchesAnalyticSolution) {
  for (tc::PlantModel model : kModels) {
    const tc::PlantDynamics plant(no_drag(), model);
    tc::RigidBodyState s = airborne_at(10.0);
    const double dt = 1e-3;
    run(plant, s, tc::PlantInput{}, dt, 1000);
    const double t = 1.0;
    const double g = 9.81;
    EXPECT_NEAR(s.position_m.z(), 10.0 - 0.5 * g * t * t, 1e-9);
    EXPECT_NEAR(s.velocity_mps.z(), -g * t, 1e-9);
    EXPECT_NEAR(s.position_m.head<2>().norm(), 0.0, 1e-12);
    EXPECT_FALSE(s.on_ground);
  }
}

TEST(PlantDynamics, HoverEquilibriumStaysPut) {
  for (tc::PlantModel model : kModels) {
    const tc::VehicleParams v{};
    const tc::PlantDynamics plant(v, model);
    tc::RigidBodyState s = airborne_at(1.5);
    tc::PlantInput in{};
    in.thrust_n = v.total_mass_kg() * v.gravity_mps2;
    run(plant, s, in, 1e-3, 5000);
    EXPECT_NEAR((s.position_m - tc::Vec3(0, 0, 1.5)).norm(), 0.0, 1e-10);
    EXPECT_NEAR(s.velocity_mps.norm(), 0.0, 1e-10);
    EXPECT_NEAR(s.attitude_rad.norm(), 0.0, 1e-12);
    EXPECT_FALSE(s.on_ground);
  }
}

TEST(PlantDynamics, Rk4IsFourthOrderOnDragDecay) {
  // With k_dl = m and thrust balancing gravity: v' = -v, so v = e^-t and x = 1 - e^-t.
  tc::VehicleParams v{};
  v.linear_drag_nspm = v.total_mass_kg();
  for (tc::PlantModel model : kModels) {
    const tc::PlantDynamics plant(v, model);
    tc::PlantInput in{};
    in.thrust_n = v.total_mass_kg() * v.gravity_mps2;
    const auto error_with = [&](double dt) {
      tc::RigidBodyState s = airborne_at(5.0);
      s.velocity_mps.x() = 1.0;
      run(plant, s, in, dt, static_cast<int>(std::lround(1.0 / dt)), 1);
      return std::abs(s.velocity_mps.x() - std::exp(-1.0)) +
             std::abs(s.position_m.x() - (1.0 - std::exp(-1.0)));
    };
    const double coarse = error_with(0.1);
    const double fine = error_with(0.05);
    EXPECT_GT(coarse, 1e-9);  // the error is measurable, far above rounding
    EXPECT_NEAR(coarse / fine, 16.0, 2.0);
  }
}

TEST(PlantDynamics, SubstepsEqualSmallerSteps) {
  const tc::VehicleParams v{};
  const tc::PlantDynamics plant(v, tc::PlantModel::rigid_body);
  tc::PlantInput in{};
  in.thrust_n = 35.0;
  in.moment_nm = tc::Vec3(0.2, -0.01, 0.05);
  tc::RigidBodyState a = airborne_at(1.0);
  tc::RigidBodyState b = a;
  plant.step(a, in, 2e-3, 2);
  plant.step(b, in, 1e-3, 1);
  plant.step(b, in, 1e-3, 1);
  EXPECT_NEAR((a.position_m - b.position_m).norm(), 0.0, 1e-15);
  EXPECT_NEAR((a.attitude_rad - b.attitude_rad).norm(), 0.0, 1e-15);
  EXPECT_NEAR((a.angular_rate_radps - b.angular_rate_radps).norm(), 0.0, 1e-14);
}

TEST(PlantDynamics, PureYawMomentGivesConstantYawAcceleration) {
  for (tc::PlantModel model : kModels) {
    const tc::VehicleParams v = no_drag();
    const tc::PlantDynamics plant(v, model);
    tc::PlantInput in{};
    in.thrust_n = v.total_mass_kg() * v.gravity_mps2;
    in.moment_nm = tc::Vec3(0.0, 0.0, 0.3);
    tc::RigidBodyState s = airborne_at(1.0);
    run(plant, s, in, 1e-3, 500);
    const double t = 0.5;
    const double psi_ddot = 0.3 / 3.072;
    EXPECT_NEAR(s.attitude_rad.z(), 0.5 * psi_ddot * t * t, 1e-12);
    EXPECT_NEAR(plant.euler_rates(s).z(), psi_ddot * t, 1e-12);
    EXPECT_NEAR(s.attitude_rad.head<2>().norm(), 0.0, 1e-14);
    EXPECT_NEAR((s.position_m - tc::Vec3(0, 0, 1)).norm(), 0.0, 1e-10);
  }
}

TEST(PlantDynamics, HumanForceAcceleratesByForceOverMass) {
  for (tc::PlantModel model : kModels) {
    const tc::VehicleParams v = no_drag();
    const tc::PlantDynamics plant(v, model);
    tc::PlantInput in{};
    in.thrust_n = v.total_mass_kg() * v.gravity_mps2;
    in.human_force_n = tc::Vec3(5.0, -3.0, 2.0);
    tc::RigidBodyState s = airborne_at(1.0);
    run(plant, s, in, 1e-3, 1000);
    const tc::Vec3 a = in.human_force_n / 3.25;
    EXPECT_NEAR((s.velocity_mps - a).norm(), 0.0, 1e-10);
    EXPECT_NEAR((s.position_m - (tc::Vec3(0, 0, 1) + 0.5 * a)).norm(), 0.0, 1e-10);
  }
}

TEST(PlantDynamics, PaperAndRigidBodyAgreeToFirstOrder) {
  const tc::VehicleParams v{};
  const tc::PlantDynamics paper(v, tc::PlantModel::paper);
  const tc::PlantDynamics rigid(v, tc::PlantModel::rigid_body);
  tc::PlantInput in{};
  in.thrust_n = 32.0;
  in.moment_nm = tc::Vec3(0.4, -0.02, 0.1);
  const auto difference = [&](double eps) {
    tc::RigidBodyState s = airborne_at(1.0);
    s.velocity_mps = tc::Vec3(0.3, -0.2, 0.1);
    s.attitude_rad = eps * tc::Vec3(1.0, -0.7, 0.5);
    s.angular_rate_radps = eps * tc::Vec3(-0.4, 0.9, 1.3);
    const tc::StateDerivative a = paper.derivative(s, in);
    const tc::StateDerivative b = rigid.derivative(s, in);
    return (a.accel_mps2 - b.accel_mps2).norm() +
           (a.attitude_rate_radps - b.attitude_rate_radps).norm() +
           (a.angular_accel_radps2 - b.angular_accel_radps2).norm();
  };
  // The first-order terms are present (tilt moves thrust sideways by about U eps / m) ...
  tc::RigidBodyState tilted = airborne_at(1.0);
  tilted.attitude_rad = tc::Vec3(0.0, 1e-2, 0.0);
  EXPECT_NEAR(paper.derivative(tilted, in).accel_mps2.x(), 32.0 * std::sin(1e-2) / 3.25, 1e-12);
  // ... but the models differ only at second order: ten times smaller angles, 100x smaller gap.
  const double d1 = difference(1e-2);
  const double d2 = difference(1e-3);
  EXPECT_LT(d1, 1e-2 * 1e-2 * 20.0);
  EXPECT_GT(d1 / d2, 60.0);
}

TEST(PlantDynamics, RigidBodyEulerKinematicsMatchRotationDerivative) {
  const tc::PlantDynamics plant(tc::VehicleParams{}, tc::PlantModel::rigid_body);
  tc::RigidBodyState s = airborne_at(1.0);
  s.attitude_rad = tc::Vec3(0.3, -0.4, 1.1);
  s.angular_rate_radps = tc::Vec3(0.7, -0.5, 1.2);
  const tc::Vec3 rates = plant.euler_rates(s);
  // R^T dR/dt = [w]x for body rates w: check with a central difference along the Euler rates.
  const double h = 1e-6;
  const Eigen::Matrix3d dR =
      (rot_zyx(s.attitude_rad + h * rates) - rot_zyx(s.attitude_rad - h * rates)) / (2.0 * h);
  const Eigen::Matrix3d W = rot_zyx(s.attitude_rad).transpose() * dR;
  EXPECT_NEAR(W(2, 1), s.angular_rate_radps.x(), 1e-8);
  EXPECT_NEAR(W(0, 2), s.angular_rate_radps.y(), 1e-8);
  EXPECT_NEAR(W(1, 0), s.angular_rate_radps.z(), 1e-8);
  EXPECT_NEAR((plant.body_rates(s) - s.angular_rate_radps).norm(), 0.0, 1e-15);
}

TEST(PlantDynamics, RigidBodyThrustFollowsZyxRotation) {
  const tc::VehicleParams v = no_drag();
  const tc::PlantDynamics plant(v, tc::PlantModel::rigid_body);
  tc::RigidBodyState s = airborne_at(1.0);
  s.attitude_rad = tc::Vec3(0.2, 0.3, -0.5);
  tc::PlantInput in{};
  in.thrust_n = 40.0;
  const tc::Vec3 expected =
      rot_zyx(s.attitude_rad) * tc::Vec3(0, 0, 40.0) / 3.25 - tc::Vec3(0, 0, 9.81);
  EXPECT_NEAR((plant.derivative(s, in).accel_mps2 - expected).norm(), 0.0, 1e-12);
}

TEST(PlantDynamics, WrenchFromHoverRotorSpeeds) {
  const tc::VehicleParams v{};
  const tc::PlantDynamics plant(v, tc::PlantModel::paper);
  const double weight = v.total_mass_kg() * v.gravity_mps2;
  const double w_hover = std::sqrt(weight / (8.0 * 1.0e-5));
  const tc::Vec4 hover = tc::Vec4::Constant(w_hover);
  const tc::Vec4 wrench = plant.wrench_from_rotor_speeds(std::vector<tc::Vec4>{hover, hover});
  EXPECT_NEAR(wrench(0), weight, 1e-9);
  EXPECT_NEAR(wrench.tail<3>().norm(), 0.0, 1e-9);

  // UAV 1 (rho = +1 m along y) faster than UAV 2: roll moment (F1 - F2) * 1 m.
  const double F1 = 4 * 1.0e-5 * 700.0 * 700.0;
  const double F2 = 4 * 1.0e-5 * 600.0 * 600.0;
  const tc::Vec4 uneven =
      plant.wrench_from_rotor_speeds(std::vector<tc::Vec4>{tc::Vec4::Constant(700.0), tc::Vec4::Constant(600.0)});
  EXPECT_NEAR(uneven(0), F1 + F2, 1e-9);
  EXPECT_NEAR(uneven(1), F1 - F2, 1e-9);
  EXPECT_NEAR(uneven(2), 0.0, 1e-12);
  EXPECT_NEAR(uneven(3), 0.0, 1e-12);

  EXPECT_THROW(plant.wrench_from_rotor_speeds(std::vector<tc::Vec4>{hover}), std::invalid_argument);
}

TEST(PlantDynamics, RestsOnTheGroundWithoutEnoughThrust) {
  for (tc::PlantModel model : kModels) {
    const tc::VehicleParams v{};
    const tc::PlantDynamics plant(v, model);
    tc::RigidBodyState s{};
    s.position_m = tc::Vec3(1.0, 2.0, 0.0);
    tc::PlantInput in{};
    in.thrust_n = 0.9 * v.total_mass_kg() * v.gravity_mps2;
    in.moment_nm = tc::Vec3(0.5, -0.3, 0.2);
    in.human_force_n = tc::Vec3(3.0, 0.0, 0.0);
    run(plant, s, in, 1e-3, 200);
    EXPECT_EQ(s.position_m, tc::Vec3(1.0, 2.0, 0.0));
    EXPECT_EQ(s.velocity_mps, tc::Vec3::Zero());
    EXPECT_EQ(s.attitude_rad, tc::Vec3::Zero());
    EXPECT_EQ(s.angular_rate_radps, tc::Vec3::Zero());
    EXPECT_TRUE(s.on_ground);
  }
}

TEST(PlantDynamics, LiftsOffWhenThrustExceedsWeight) {
  const tc::VehicleParams v{};
  const tc::PlantDynamics plant(v, tc::PlantModel::paper);
  tc::RigidBodyState s{};
  tc::PlantInput in{};
  in.thrust_n = 1.1 * v.total_mass_kg() * v.gravity_mps2;
  plant.step(s, in, 1e-3, 2);
  EXPECT_GT(s.position_m.z(), 0.0);
  EXPECT_FALSE(s.on_ground);
  // z = a t^2 / 2 with a = 0.1 g, drag negligible over 1 ms.
  EXPECT_NEAR(s.position_m.z(), 0.5 * 0.1 * 9.81 * 1e-6, 1e-10);
}

TEST(PlantDynamics, LandingComesToRest) {
  for (tc::PlantModel model : kModels) {
    const tc::VehicleParams v{};
    const tc::PlantDynamics plant(v, model);
    tc::RigidBodyState s = airborne_at(0.01);
    s.velocity_mps = tc::Vec3(0.2, 0.0, -1.0);
    s.attitude_rad = tc::Vec3(0.01, -0.02, 0.3);
    tc::PlantInput in{};
    in.thrust_n = 0.5 * v.total_mass_kg() * v.gravity_mps2;
    run(plant, s, in, 1e-3, 50);
    EXPECT_TRUE(s.on_ground);
    EXPECT_EQ(s.position_m.z(), 0.0);
    EXPECT_EQ(s.velocity_mps, tc::Vec3::Zero());
    EXPECT_EQ(s.attitude_rad, tc::Vec3::Zero());
  }
}

TEST(PlantDynamics, RejectsInvalidStepArguments) {
  const tc::PlantDynamics plant(tc::VehicleParams{}, tc::PlantModel::paper);
  tc::RigidBodyState s{};
  EXPECT_THROW(plant.step(s, tc::PlantInput{}, 0.0, 2), std::invalid_argument);
  EXPECT_THROW(plant.step(s, tc::PlantInput{}, 1e-3, 0), std::invalid_argument);
  tc::VehicleParams one{};
  one.attachment_points_m = {tc::Vec3::Zero()};
  EXPECT_THROW(tc::PlantDynamics(one, tc::PlantModel::paper), std::invalid_argument);
}
