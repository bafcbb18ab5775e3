// The DART world against physics and against the built-in world (docs/worlds.md, issue
// "Fly in a physics engine nobody here wrote", item 3): the weld joints carry the payload's
// weight and a push as Newton says, free flight agrees with the built-in full rigid-body model
// and converges to it as DART's step shrinks, contact holds the vehicle on its gear.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tandem/chain/stages.hpp"
#include "tandem/config/config.hpp"
#include "tandem/control/mixer.hpp"
#include "tandem/world/world.hpp"

using namespace tandem;
using control::Vec3;
using control::Vec4;

namespace {

control::Params params_with(const std::vector<std::string>& sets) { return config::load_params(std::nullopt, sets); }

/// Every UAV's rotor speeds for thrust `thrust_n` each and moment `moment_nm` each.
std::vector<Vec4> speeds_for(const control::Params& p, double thrust_n, const Vec3& moment_nm) {
  const control::Mixer mixer(p.plant.vehicle.arm_length_m, p.plant.vehicle.rotor);
  const Vec4 f = mixer.rotor_thrusts(thrust_n, moment_nm);
  Vec4 w;
  for (int j = 0; j < 4; ++j) w(j) = std::sqrt(f(j) / p.plant.vehicle.rotor.thrust_coeff_n_per_radps2);
  return std::vector<Vec4>(static_cast<std::size_t>(p.plant.vehicle.uav_count()), w);
}

struct Wrenches {
  std::vector<Vec3> force, torque;
};

Wrenches wrenches_of(const world::World& w, int n, const Vec3& human_force) {
  Wrenches out{std::vector<Vec3>(n), std::vector<Vec3>(n)};
  Vec3 accel, angular;
  w.accelerations(human_force, accel, angular);
  w.sensor_wrenches(human_force, accel, out.force, out.torque);
  return out;
}

double hover_thrust_each(const control::Params& p) {
  return p.plant.vehicle.total_mass_kg() * p.plant.vehicle.gravity_mps2 / p.plant.vehicle.uav_count();
}

}  // namespace

TEST(DartWorld, HoverEachWeldCarriesItsShareOfThePayloadsWeight) {
  const auto p = params_with({"plant.engine=dart"});
  auto w = world::make_world(p, Vec3(0.0, 0.0, 2.0));
  const auto speeds = speeds_for(p, hover_thrust_each(p), Vec3::Zero());
  for (int k = 0; k < 100; ++k) w->step(speeds, Vec3::Zero(), p.control.dt_s());
  const auto& v = p.plant.vehicle;
  const double share = v.payload_mass_kg * v.gravity_mps2 / v.uav_count();
  const Wrenches got = wrenches_of(*w, v.uav_count(), Vec3::Zero());
  for (int i = 0; i < v.uav_count(); ++i) {
    EXPECT_NEAR(got.force[i].z(), share, 1e-6) << "uav " << i + 1;   // up, on the payload
    EXPECT_NEAR(got.force[i].x(), 0.0, 1e-6) << "uav " << i + 1;
    EXPECT_NEAR(got.force[i].y(), 0.0, 1e-6) << "uav " << i + 1;
  }
  // At hover nothing moves.
  EXPECT_NEAR(w->state().position_m.z(), 2.0, 1e-9);
  EXPECT_LT(w->state().velocity_mps.norm(), 1e-9);
  EXPECT_FALSE(w->state().on_ground);
}

TEST(DartWorld, APushIsWhatTheWeldsDoNotCarry) {
  // Hover thrust and a constant horizontal push at the grip: the system accelerates with
  // F_h / m_s; Newton on the beam, m_p a = sum F_i + F_h - m_p g e_z, gives back the push
  // from the welds' wrenches and the engine's acceleration (quasi-static: no rotation).
  const auto p = params_with({"plant.engine=dart"});
  auto w = world::make_world(p, Vec3(0.0, 0.0, 2.0));
  const auto speeds = speeds_for(p, hover_thrust_each(p), Vec3::Zero());
  const Vec3 push(3.0, -1.5, 0.0);
  for (int k = 0; k < 50; ++k) w->step(speeds, push, p.control.dt_s());
  const auto& v = p.plant.vehicle;
  Vec3 accel, angular;
  w->accelerations(push, accel, angular);
  // Drag (k_dl v) is small after 50 ms, but it is there: the acceleration says what acted.
  EXPECT_NEAR(accel.x(), push.x() / v.total_mass_kg(), 1e-3);
  const Wrenches got = wrenches_of(*w, v.uav_count(), push);
  Vec3 carried = Vec3::Zero();
  for (const Vec3& f : got.force) carried += f;   // body = world axes: no rotation
  const Vec3 push_from_welds = v.payload_mass_kg * (accel + Vec3(0.0, 0.0, v.gravity_mps2)) - carried;
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(push_from_welds(a), push(a), 1e-6) << "axis " << a;
  EXPECT_LT(w->state().attitude_rad.norm(), 1e-9);
}

TEST(DartWorld, APushOnTheGroundReadsAsTheAppliedForceWithinTheSensorNoise) {
  // Quasi-static: the vehicle rests on its gear and the person pushes the beam sideways. The
  // beam does not move, so the welds carry the push on to the quadrotors and the ground. The
  // sensors' readings (the welds' wrenches with the default biases and 0.05 N of noise per axis)
  // go through the plant stage and the force bridge as in a flight: after the tare, the bridge's
  // estimate is the applied force within the noise of N sensors.
  const double noise_n = 0.05;
  const auto p = params_with({"plant.engine=dart", "plant.sensors.force_noise_std_n=" + std::to_string(noise_n)});
  control::Scenario scenario;
  scenario.name = "push-on-the-ground";
  scenario.duration_s = 1.5;
  const Vec3 push(3.0, -1.5, 0.0);
  scenario.forces.push_back({0.3, 1.0, push});   // after the bridge's 0.1 s tare
  chain::PlantStage plant(p, scenario);
  chain::ForceBridgeStage bridge(p);
  const int n = p.plant.vehicle.uav_count();
  std::vector<msg::RotorCmd> idle(n);
  for (int i = 0; i < n; ++i) idle[i].uav_id = static_cast<std::uint8_t>(i + 1);   // clamped to the minimum speed
  const double dt = p.control.dt_s();
  const double bound = 5.0 * noise_n * std::sqrt(static_cast<double>(n));   // 5 sigma of a sum of N
  Vec3 sum = Vec3::Zero();
  int samples = 0;
  for (long long k = 0; k < std::llround(scenario.duration_s / dt); ++k) {
    const msg::PlantState state = plant.state_message();
    const msg::HumanWrench estimate = bridge.step(plant.sensor_messages(state), state);
    const double t = plant.time_s();
    if (t >= 0.5 && t < 1.3) {   // the push, 0.2 s after its start (noise alone: 5 sigma)
      ASSERT_TRUE(estimate.tared);
      ASSERT_TRUE(state.on_ground) << "t " << t;
      for (int a = 0; a < 3; ++a) {
        ASSERT_TRUE(std::isfinite(estimate.force_n[a]));
        EXPECT_NEAR(estimate.force_n[a], push(a), bound) << "axis " << a << " t " << t;
        sum(a) += estimate.force_n[a];
      }
      ++samples;
    }
    for (auto& c : idle) c.header.step = plant.step();
    plant.apply(idle);
  }
  ASSERT_EQ(samples, 800);
  // The mean of 800 samples: their noise averages out, the tare's (the mean of its own samples)
  // stays in every one of them. 5 sigma of both.
  const Vec3 mean = sum / samples;
  const double tare_samples = std::round(p.control.bridge.tare_duration_s / dt);
  const double mean_bound = bound * (1.0 / std::sqrt(tare_samples) + 1.0 / std::sqrt(samples));
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(mean(a), push(a), mean_bound) << "axis " << a;
  EXPECT_LT((plant.rigid_state().position_m - Vec3::Zero()).norm(), 1e-3) << "the vehicle slid";
}

namespace {

/// Free flight from the same state with the same rotor speeds (an unbalanced set, so that the
/// vehicle turns on every axis) in the built-in full rigid-body world and in DART with
/// `substeps`: the largest position and attitude difference over `duration_s`.
std::pair<double, double> free_flight_difference(int substeps, double duration_s) {
  const auto builtin_params = params_with({"plant.dynamics_model=rigid_body", "plant.integrator_substeps=4"});
  const auto dart_params = params_with({"plant.engine=dart", "plant.dart.substeps=" + std::to_string(substeps)});
  auto builtin = world::make_world(builtin_params, Vec3(0.0, 0.0, 20.0));
  auto dart = world::make_world(dart_params, Vec3(0.0, 0.0, 20.0));
  const double each = hover_thrust_each(builtin_params);
  std::vector<Vec4> speeds = speeds_for(builtin_params, each * 1.02, Vec3(0.004, -0.003, 0.002));
  speeds[1] = speeds_for(builtin_params, each * 0.99, Vec3(-0.002, 0.001, 0.0))[1];
  const double dt = builtin_params.control.dt_s();
  double position = 0.0, attitude = 0.0;
  const long long steps = std::llround(duration_s / dt);
  for (long long k = 0; k < steps; ++k) {
    builtin->step(speeds, Vec3::Zero(), dt);
    dart->step(speeds, Vec3::Zero(), dt);
    position = std::max(position, (builtin->state().position_m - dart->state().position_m).norm());
    attitude = std::max(attitude, (builtin->state().attitude_rad - dart->state().attitude_rad).norm());
  }
  EXPECT_GT(builtin->state().attitude_rad.norm(), 0.05) << "the flight does not turn";
  return {position, attitude};
}

}  // namespace

TEST(DartWorld, FreeFlightAgreesWithTheBuiltInRigidBodyWorldAndConverges) {
  // At the plant's step (DART's default substeps) within 1 mm / 1 mrad over 2 s.
  const auto [position, attitude] = free_flight_difference(control::DartWorldParams{}.substeps, 2.0);
  EXPECT_LT(position, 1e-3);
  EXPECT_LT(attitude, 1e-3);
  // DART integrates semi-implicitly (first order): halving its step halves the difference.
  std::vector<double> errors;
  for (int substeps : {1, 2, 4, 8}) {
    const auto [p, a] = free_flight_difference(substeps, 2.0);
    errors.push_back(p + a);
    std::printf("substeps %d: position %.3g m, attitude %.3g rad\n", substeps, p, a);
  }
  for (std::size_t i = 1; i < errors.size(); ++i) {
    const double order = std::log2(errors[i - 1] / errors[i]);
    std::printf("order of convergence %zu: %.2f\n", i, order);
    EXPECT_GT(order, 0.8) << "from " << errors[i - 1] << " to " << errors[i];
  }
}

TEST(DartWorld, RestsOnItsGearAndTakesOffByThrust) {
  const auto p = params_with({"plant.engine=dart"});
  auto w = world::make_world(p, Vec3(0.5, -0.25, 0.0));
  EXPECT_TRUE(w->state().on_ground);
  EXPECT_NEAR(w->state().position_m.z(), 0.0, 1e-3);
  const auto idle = speeds_for(p, 0.1, Vec3::Zero());
  for (int k = 0; k < 500; ++k) w->step(idle, Vec3::Zero(), p.control.dt_s());
  EXPECT_TRUE(w->state().on_ground);
  EXPECT_NEAR(w->state().position_m.z(), 0.0, 1e-3);
  EXPECT_NEAR(w->state().position_m.x(), 0.5, 1e-6);
  // At rest the welds carry the payload as in the air.
  const auto& v = p.plant.vehicle;
  const Wrenches rest = wrenches_of(*w, v.uav_count(), Vec3::Zero());
  for (int i = 0; i < v.uav_count(); ++i) {
    EXPECT_NEAR(rest.force[i].z(), v.payload_mass_kg * v.gravity_mps2 / v.uav_count(), 1e-3) << "uav " << i + 1;
  }
  const auto climb = speeds_for(p, hover_thrust_each(p) * 1.2, Vec3::Zero());
  for (int k = 0; k < 500; ++k) w->step(climb, Vec3::Zero(), p.control.dt_s());
  EXPECT_FALSE(w->state().on_ground);
  EXPECT_GT(w->state().position_m.z(), 0.1);
}

TEST(DartWorld, AnInertiaBelowTheQuadrotorsOwnIsAnErrorNamingIt) {
  const auto p = params_with({"plant.engine=dart", "plant.inertia_kgm2=[1.0, 0.051, 3.072]"});
  try {
    world::make_world(p, Vec3::Zero());
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("plant.inertia_kgm2"), std::string::npos) << e.what();
  }
}
