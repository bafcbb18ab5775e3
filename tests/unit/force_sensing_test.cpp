#include "tandem/control/force_sensing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace tc = tandem::control;
using tc::Vec3;

namespace {

Eigen::Matrix3d rot_zyx(const Vec3& a) {
  const double cf = std::cos(a.x()), sf = std::sin(a.x());
  const double ct = std::cos(a.y()), st = std::sin(a.y());
  const double cp = std::cos(a.z()), sp = std::sin(a.z());
  Eigen::Matrix3d Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, cf, -sf, 0, sf, cf;
  Ry << ct, 0, st, 0, 1, 0, -st, 0, ct;
  Rz << cp, -sp, 0, sp, cp, 0, 0, 0, 1;
  return Rz * Ry * Rx;
}

struct SensorRig {
  tc::VehicleParams vehicle;
  tc::SensorParams sensors;
};

SensorRig setup_with(int n) {
  SensorRig s;
  s.vehicle.attachment_points_m.clear();
  s.sensors.force_bias_n.clear();
  s.sensors.torque_bias_nm.clear();
  s.sensors.mounting_yaw_rad.clear();
  for (int i = 0; i < n; ++i) {
    s.vehicle.attachment_points_m.emplace_back(0.05 * i, 1.0 - 2.0 * i / (n - 1), 0.0);
    s.sensors.force_bias_n.emplace_back(0.3 - 0.2 * i, 0.1 * i, -0.4 + 0.25 * i);
    s.sensors.torque_bias_nm.emplace_back(0.01 * i, -0.02, 0.005 * i);
    s.sensors.mounting_yaw_rad.push_back(0.7 * i);
  }
  return s;
}

std::string message_of_model(const tc::VehicleParams& v, const tc::SensorParams& s) {
  try {
    tc::ForceSensorModel model(v, s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no exception";
}

}  // namespace

TEST(ForceSensing, RotationBodyToWorldIsZyx) {
  const Vec3 att(0.3, -0.2, 1.4);
  EXPECT_LT((tc::rotation_body_to_world(att) - rot_zyx(att)).norm(), 1e-15);
}

TEST(ForceSensing, ReadingsWorkedByHand) {
  tc::VehicleParams v{};  // m_p = 0.45 kg, rho = (0, +-1, 0)
  tc::SensorParams s{};
  s.force_bias_n = {Vec3::Zero(), Vec3(0.1, 0.2, 0.3)};
  s.torque_bias_nm = {Vec3::Zero(), Vec3::Zero()};
  s.mounting_yaw_rad = {0.0, tc::kPi / 2.0};
  const tc::ForceSensorModel model(v, s);
  const auto r = model.readings(Vec3::Zero(), Vec3::Zero(), Vec3(4.0, 0.0, 0.0), {}, {});
  ASSERT_EQ(r.size(), 2u);
  const double fz = 0.45 * 9.81 / 2.0;
  // Each UAV carries (m_p g e_z - F_h) / 2 = (-2, 0, fz).
  EXPECT_LT((r[0].force_n - Vec3(-2.0, 0.0, fz)).norm(), 1e-12);
  // -(rho x f) with rho = (0, 1, 0): -(fz, 0, 2).
  EXPECT_LT((r[0].torque_nm - Vec3(-fz, 0.0, -2.0)).norm(), 1e-12);
  // Sensor 2 is turned by 90 deg: body (x, y, z) reads as (y, -x, z); bias added afterwards.
  EXPECT_LT((r[1].force_n - Vec3(0.1, 2.2, fz + 0.3)).norm(), 1e-12);
  // rho = (0, -1, 0): -(rho x f) = (fz, 0, 2) in the body frame -> (0, -fz, 2) in the sensor.
  EXPECT_LT((r[1].torque_nm - Vec3(0.0, -fz, 2.0)).norm(), 1e-12);
}

TEST(ForceSensing, ReadingsFollowAttitudeAndAcceleration) {
  const SensorRig st = setup_with(3);
  const tc::ForceSensorModel model(st.vehicle, st.sensors);
  const Vec3 att(0.1, -0.15, 0.8);
  const Vec3 acc(0.5, -0.3, 1.2);
  const Vec3 fh(2.0, -1.0, 0.5);
  const std::vector<Vec3> noise{Vec3(0.01, 0, 0), Vec3(0, 0.02, 0), Vec3(0, 0, -0.03)};
  const auto r = model.readings(att, acc, fh, noise, {});
  const Vec3 share_world = (0.45 * (acc + Vec3(0, 0, 9.81)) - fh) / 3.0;
  const Vec3 share_body = rot_zyx(att).transpose() * share_world;
  for (std::size_t i = 0; i < 3; ++i) {
    const double y = st.sensors.mounting_yaw_rad[i];
    const Eigen::Matrix3d Rz = rot_zyx(Vec3(0, 0, y));
    const Vec3 expected_f = Rz.transpose() * share_body + st.sensors.force_bias_n[i] + noise[i];
    const Vec3 expected_t =
        Rz.transpose() * (-st.vehicle.attachment_points_m[i].cross(share_body)) +
        st.sensors.torque_bias_nm[i];
    EXPECT_LT((r[i].force_n - expected_f).norm(), 1e-12) << i;
    EXPECT_LT((r[i].torque_nm - expected_t).norm(), 1e-12) << i;
  }
}

TEST(ForceSensing, ExactEstimateAfterTaringWithoutNoise) {
  for (int n : {2, 3, 4}) {
    const SensorRig st = setup_with(n);
    const tc::ForceSensorModel sensor(st.vehicle, st.sensors);
    tc::SensorParams geometry = st.sensors;
    for (auto& b : geometry.force_bias_n) b.setZero();  // the bridge does not know the bias
    tc::BridgeParams bridge{};
    const double dt = 1e-3;
    const tc::WrenchEstimator est(st.vehicle, geometry, bridge, dt);
    tc::WrenchEstimatorState state = est.initial_state();
    // Taring while sitting slightly tilted and vibrating, without a human force.
    for (int k = 0; k < 100; ++k) {
      const Vec3 att(0.02 * std::sin(0.1 * k), -0.01, 0.3);
      const Vec3 acc(0.1 * std::cos(0.2 * k), 0.0, 0.05 * std::sin(0.3 * k));
      const auto e = est.update(state, sensor.readings(att, acc, Vec3::Zero(), {}, {}), att, acc);
      EXPECT_FALSE(e.tared);
      EXPECT_EQ(e.force_n, Vec3::Zero());
    }
    EXPECT_TRUE(state.tared);
    for (int k = 0; k < 50; ++k) {
      const Vec3 att(0.2 * std::sin(0.05 * k), -0.3 + 0.01 * k, 1.0 - 0.02 * k);
      const Vec3 acc(1.5 * std::cos(0.1 * k), -0.7, 2.0 * std::sin(0.07 * k));
      const Vec3 fh(10.0 * std::sin(0.03 * k), -4.0 + 0.1 * k, 3.0 * std::cos(0.11 * k));
      const auto e = est.update(state, sensor.readings(att, acc, fh, {}, {}), att, acc);
      EXPECT_TRUE(e.tared);
      EXPECT_LT((e.force_n - fh).norm(), 1e-9) << "N=" << n << " k=" << k;
    }
  }
}

TEST(ForceSensing, TorqueEstimateSumsCorrectedTorquesInTheWorldFrame) {
  const SensorRig st = setup_with(3);  // asymmetric in x, so the UAV moments do not cancel
  const tc::ForceSensorModel sensor(st.vehicle, st.sensors);
  const tc::WrenchEstimator est(st.vehicle, st.sensors, tc::BridgeParams{}, 1e-3);
  tc::WrenchEstimatorState state = est.initial_state();
  for (int k = 0; k < 100; ++k) {
    est.update(state, sensor.readings(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), {}, {}),
               Vec3::Zero(), Vec3::Zero());
  }
  const Vec3 att(0.1, 0.2, -0.4);
  const Vec3 acc(0.3, 0.0, -0.2);
  const Vec3 fh(3.0, 1.0, -2.0);
  const auto e = est.update(state, sensor.readings(att, acc, fh, {}, {}), att, acc);
  const Eigen::Matrix3d R = rot_zyx(att);
  const Vec3 share_body = R.transpose() * (0.45 * (acc + Vec3(0, 0, 9.81)) - fh) / 3.0;
  Vec3 expected = Vec3::Zero();
  for (const Vec3& rho : st.vehicle.attachment_points_m) expected += -(R * rho.cross(share_body));
  EXPECT_GT(expected.norm(), 0.01);
  EXPECT_LT((e.torque_nm - expected).norm(), 1e-9);
}

TEST(ForceSensing, NoiseStandardDeviationGrowsWithSqrtN) {
  for (int n : {2, 4}) {
    const SensorRig st = setup_with(n);
    const tc::ForceSensorModel sensor(st.vehicle, st.sensors);
    const tc::WrenchEstimator est(st.vehicle, st.sensors, tc::BridgeParams{}, 1e-3);
    tc::WrenchEstimatorState state = est.initial_state();
    const double sigma = 0.2;
    std::mt19937_64 rng(42 + n);
    std::normal_distribution<double> normal(0.0, sigma);
    const auto noise = [&] {
      std::vector<Vec3> v(static_cast<std::size_t>(n));
      for (auto& x : v) x = Vec3(normal(rng), normal(rng), normal(rng));
      return v;
    };
    const Vec3 att(0.1, -0.05, 0.6);
    const Vec3 acc(0.2, 0.1, -0.3);
    for (int k = 0; k < 100; ++k) {
      est.update(state, sensor.readings(att, acc, Vec3::Zero(), noise(), {}), att, acc);
    }
    ASSERT_TRUE(state.tared);
    const Vec3 fh(5.0, -2.0, 1.0);
    const int samples = 20000;
    Vec3 sum = Vec3::Zero();
    Vec3 sum_sq = Vec3::Zero();
    for (int k = 0; k < samples; ++k) {
      const auto e = est.update(state, sensor.readings(att, acc, fh, noise(), {}), att, acc);
      const Vec3 err = e.force_n - fh;
      sum += err;
      sum_sq += err.cwiseProduct(err);
    }
    const Vec3 mean = sum / samples;
    const Vec3 var = sum_sq / samples - mean.cwiseProduct(mean);
    // F_h = m_p (a + g e_z) - sum_i R Rz_i (reading_i - bias_i): N independent isotropic noise
    // vectors rotated and summed, so each world axis has variance N sigma^2.
    const double expected_std = sigma * std::sqrt(static_cast<double>(n));
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_NEAR(std::sqrt(var(axis)), expected_std, 0.15 * expected_std) << "N=" << n;
      // The tared bias is a mean over 100 noisy samples: offset std expected_std / 10.
      EXPECT_LT(std::abs(mean(axis)), 5.0 * expected_std / 10.0) << "N=" << n;
    }
  }
}

TEST(ForceSensing, TaringLastsTheConfiguredNumberOfSamples) {
  const tc::VehicleParams v{};
  const tc::SensorParams s{};
  const tc::ForceSensorModel sensor(v, s);
  const auto readings = sensor.readings(Vec3::Zero(), Vec3::Zero(), Vec3(3.0, 0, 0), {}, {});
  struct Case {
    double duration;
    double dt;
    int expected;
  };
  for (const Case c : {Case{0.1, 1e-3, 100}, Case{0.0104, 1e-3, 10}, Case{0.0, 1e-3, 1},
                       Case{0.05, 0.02, 3}}) {
    tc::BridgeParams bridge{};
    bridge.tare_duration_s = c.duration;
    const tc::WrenchEstimator est(v, s, bridge, c.dt);
    tc::WrenchEstimatorState state = est.initial_state();
    for (int k = 0; k < c.expected; ++k) {
      const auto e = est.update(state, readings, Vec3::Zero(), Vec3::Zero());
      EXPECT_FALSE(e.tared) << c.duration;
      EXPECT_EQ(e.force_n, Vec3::Zero());
    }
    const auto e = est.update(state, readings, Vec3::Zero(), Vec3::Zero());
    EXPECT_TRUE(e.tared) << c.duration;
  }
}

TEST(ForceSensing, LowPassMatchesContinuousFirstOrderResponse) {
  const tc::VehicleParams v{};
  const tc::SensorParams s{};
  const tc::ForceSensorModel sensor(v, s);
  tc::BridgeParams bridge{};
  bridge.lowpass_time_constant_s = 0.05;
  const double dt = 1e-3;
  const tc::WrenchEstimator est(v, s, bridge, dt);
  tc::WrenchEstimatorState state = est.initial_state();
  const auto none = sensor.readings(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), {}, {});
  for (int k = 0; k < 100; ++k) est.update(state, none, Vec3::Zero(), Vec3::Zero());
  EXPECT_LT(est.update(state, none, Vec3::Zero(), Vec3::Zero()).force_n.norm(), 1e-12);
  const Vec3 fh(6.0, -3.0, 2.0);
  const auto pushed = sensor.readings(Vec3::Zero(), Vec3::Zero(), fh, {}, {});
  for (int k = 1; k <= 200; ++k) {
    const auto e = est.update(state, pushed, Vec3::Zero(), Vec3::Zero());
    // A step held over each sample: the exact discretisation equals 1 - exp(-t / tau).
    const Vec3 expected = fh * (1.0 - std::exp(-k * dt / 0.05));
    EXPECT_LT((e.force_n - expected).norm(), 1e-9) << k;
  }
}

TEST(ForceSensing, WrongListSizesThrow) {
  const tc::VehicleParams v{};
  tc::SensorParams s{};
  s.force_bias_n.pop_back();
  EXPECT_NE(message_of_model(v, s).find("sensors.force_bias_n"), std::string::npos);
  s = tc::SensorParams{};
  s.torque_bias_nm.push_back(Vec3::Zero());
  EXPECT_NE(message_of_model(v, s).find("sensors.torque_bias_nm"), std::string::npos);
  s = tc::SensorParams{};
  s.mounting_yaw_rad = {0.0};
  EXPECT_NE(message_of_model(v, s).find("sensors.mounting_yaw_rad"), std::string::npos);
  EXPECT_THROW(tc::WrenchEstimator(v, s, tc::BridgeParams{}, 1e-3), std::invalid_argument);

  const tc::ForceSensorModel model(v, tc::SensorParams{});
  EXPECT_THROW(model.readings(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), std::vector<Vec3>{Vec3::Zero()}, {}),
               std::invalid_argument);
  const tc::WrenchEstimator est(v, tc::SensorParams{}, tc::BridgeParams{}, 1e-3);
  tc::WrenchEstimatorState state = est.initial_state();
  EXPECT_THROW(est.update(state, std::vector<tc::FtReading>{tc::FtReading{}}, Vec3::Zero(), Vec3::Zero()),
               std::invalid_argument);
  EXPECT_THROW(tc::WrenchEstimator(v, tc::SensorParams{}, tc::BridgeParams{}, 0.0),
               std::invalid_argument);
}
