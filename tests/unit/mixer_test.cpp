#include "tandem/control/mixer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace tc = tandem::control;

namespace {

// eq. total_i_thrust_moments written out by hand, independent of the Mixer's matrices.
tc::Vec4 wrench_by_hand(const tc::Vec4& w, double d, const tc::RotorParams& r) {
  tc::Vec4 f;
  for (int j = 0; j < 4; ++j) f(j) = r.thrust_coeff_n_per_radps2 * w(j) * w(j);
  const double c = r.moment_coeff_nm_per_radps2 / r.thrust_coeff_n_per_radps2;
  return {f(0) + f(1) + f(2) + f(3), d * (f(1) - f(3)), d * (f(2) - f(0)),
          c * (f(0) - f(1) + f(2) - f(3))};
}

}  // namespace

TEST(Mixer, ForwardModelMatchesPlusConfiguration) {
  const tc::RotorParams rotor{};
  const double d = 0.225;
  const tc::Mixer mixer(d, rotor);
  const tc::Vec4 w(400.0, 550.0, 700.0, 820.0);
  const tc::Vec4 expected = wrench_by_hand(w, d, rotor);
  EXPECT_LT((mixer.wrench_from_speeds(w) - expected).norm(), 1e-12);
}

TEST(Mixer, PureRollMomentUsesRotorsTwoAndFour) {
  const double d = 0.225;
  const tc::Mixer mixer(d, tc::RotorParams{});
  const double tau_x = 0.9;
  const tc::Vec4 f = mixer.rotor_thrusts(0.0, tc::Vec3(tau_x, 0.0, 0.0));
  // Rotor 2 (+y) pushes up and rotor 4 (-y) down by tau_x / (2 d); 1 and 3 are idle.
  EXPECT_NEAR(f(0), 0.0, 1e-14);
  EXPECT_NEAR(f(1), tau_x / (2.0 * d), 1e-14);
  EXPECT_NEAR(f(2), 0.0, 1e-14);
  EXPECT_NEAR(f(3), -tau_x / (2.0 * d), 1e-14);
}

TEST(Mixer, PureYawMomentUsesDragTorques) {
  const tc::RotorParams rotor{};
  const tc::Mixer mixer(0.225, rotor);
  const double tau_z = 0.1;
  const double c = rotor.moment_coeff_nm_per_radps2 / rotor.thrust_coeff_n_per_radps2;
  const tc::Vec4 f = mixer.rotor_thrusts(0.0, tc::Vec3(0.0, 0.0, tau_z));
  // Rotors 1 and 3 give +z reaction torque.
  EXPECT_NEAR(f(0), tau_z / (4.0 * c), 1e-12);
  EXPECT_NEAR(f(1), -tau_z / (4.0 * c), 1e-12);
  EXPECT_NEAR(f(2), tau_z / (4.0 * c), 1e-12);
  EXPECT_NEAR(f(3), -tau_z / (4.0 * c), 1e-12);
}

TEST(Mixer, RoundTripWrenchSpeedsWrench) {
  const tc::RotorParams rotor{};
  const double d = 0.225;
  const tc::Mixer mixer(d, rotor);
  const tc::Vec4 wrenches[] = {
      {15.0, 0.0, 0.0, 0.0}, {15.0, 0.4, -0.3, 0.05}, {20.0, -0.8, 0.6, -0.1}, {8.0, 0.1, 0.2, 0.02}};
  for (const tc::Vec4& wrench : wrenches) {
    const tc::RotorSpeeds speeds = mixer.rotor_speeds(wrench(0), wrench.tail<3>());
    for (bool s : speeds.saturated) EXPECT_FALSE(s);
    const tc::Vec4 back = wrench_by_hand(speeds.speed_radps, d, rotor);
    EXPECT_LT((back - wrench).norm(), 1e-9) << wrench.transpose();
    EXPECT_LT((mixer.wrench_from_speeds(speeds.speed_radps) - wrench).norm(), 1e-9);
  }
}

TEST(Mixer, HoverSpeedOfTheDefaultSystem) {
  const tc::VehicleParams vehicle{};
  const tc::Mixer mixer(vehicle.arm_length_m, vehicle.rotor);
  const double m_s = vehicle.total_mass_kg();
  ASSERT_NEAR(m_s, 3.25, 1e-12);
  const double per_uav = m_s * vehicle.gravity_mps2 / 2.0;
  const tc::RotorSpeeds speeds = mixer.rotor_speeds(per_uav, tc::Vec3::Zero());
  const double expected = std::sqrt(m_s * vehicle.gravity_mps2 / (8.0 * 1.0e-5));
  EXPECT_NEAR(expected, 631.3, 0.05);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(speeds.speed_radps(j), expected, 1e-9);
}

TEST(Mixer, ClampsToSpeedLimitsAndFlagsSaturation) {
  const tc::RotorParams rotor{};
  const double d = 0.225;
  const tc::Mixer mixer(d, rotor);
  // Rotor 2 needs 15/4 + 3/(2d) = 10.4 N > k_f w_max^2 = 10 N; rotor 4 needs 15/4 - 6.67 < 0.
  const tc::RotorSpeeds speeds = mixer.rotor_speeds(15.0, tc::Vec3(3.0, 0.0, 0.0));
  EXPECT_FALSE(speeds.saturated[0]);
  EXPECT_TRUE(speeds.saturated[1]);
  EXPECT_FALSE(speeds.saturated[2]);
  EXPECT_TRUE(speeds.saturated[3]);
  EXPECT_DOUBLE_EQ(speeds.speed_radps(1), rotor.speed_max_radps);
  EXPECT_DOUBLE_EQ(speeds.speed_radps(3), rotor.speed_min_radps);
  EXPECT_NEAR(speeds.speed_radps(0), std::sqrt(3.75 / rotor.thrust_coeff_n_per_radps2), 1e-9);
}

TEST(Mixer, SmallPositiveThrustBelowMinimumSpeedIsClamped) {
  const tc::RotorParams rotor{};
  const tc::Mixer mixer(0.225, rotor);
  // 4 x 0.05 N: w = sqrt(0.05 / 1e-5) = 70.7 rad/s < 100 rad/s.
  const tc::RotorSpeeds speeds = mixer.rotor_speeds(0.2, tc::Vec3::Zero());
  for (int j = 0; j < 4; ++j) {
    EXPECT_TRUE(speeds.saturated[static_cast<std::size_t>(j)]);
    EXPECT_DOUBLE_EQ(speeds.speed_radps(j), rotor.speed_min_radps);
  }
}

TEST(Mixer, NegativeThrustGivesMinimumSpeed) {
  const tc::RotorParams rotor{};
  const tc::Mixer mixer(0.225, rotor);
  const tc::RotorSpeeds speeds = mixer.rotor_speeds(-4.0, tc::Vec3::Zero());
  for (int j = 0; j < 4; ++j) {
    EXPECT_DOUBLE_EQ(speeds.speed_radps(j), rotor.speed_min_radps);
    EXPECT_TRUE(speeds.saturated[static_cast<std::size_t>(j)]);
  }
}

TEST(Mixer, RejectsInvalidParameters) {
  tc::RotorParams rotor{};
  EXPECT_THROW(tc::Mixer(0.0, rotor), std::invalid_argument);
  rotor.thrust_coeff_n_per_radps2 = -1.0;
  EXPECT_THROW(tc::Mixer(0.225, rotor), std::invalid_argument);
  rotor = tc::RotorParams{};
  rotor.speed_max_radps = 50.0;
  try {
    tc::Mixer mixer(0.225, rotor);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("speed_max_radps"), std::string::npos);
  }
}
