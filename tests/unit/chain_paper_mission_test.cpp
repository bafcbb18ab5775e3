// The paper mission (scenarios/paper-mission.yaml) in process with the default parameters
// (config/default.yaml): take-off, the admittance engaging, an upward push, a zigzag of pushes,
// and a soft landing.
#include <gtest/gtest.h>

#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"

using namespace tandem;

TEST(PaperMission, FliesTheZigzagAndLandsSoftly) {
  const std::string root = TANDEM_SOURCE_DIR;
  const control::Params params = config::load_params(root + "/config/default.yaml", {});
  const control::Scenario scenario = config::load_scenario(root + "/scenarios/paper-mission.yaml");
  ASSERT_TRUE(scenario.landing.has_value());
  ASSERT_GE(scenario.forces.size(), 4u) << "the mission should push several times";

  const auto log = chain::simulate(params, scenario);
  const auto& s = log.summary();
  EXPECT_FALSE(s.diverged);
  EXPECT_FALSE(s.crashed);
  ASSERT_TRUE(s.touchdown_speed_mps.has_value()) << "never touched down";
  EXPECT_LT(*s.touchdown_speed_mps, 0.5);
  EXPECT_EQ(s.final_position_m[2], 0.0);
  EXPECT_LT(s.max_position_error_m, 0.10);
  // The system went where the pushes sent it: every axis' final displacement is the gated
  // impulse over the virtual damping (the landing keeps x and y).
  for (int axis = 0; axis < 2; ++axis) {
    EXPECT_NEAR(s.final_position_m[axis], s.force_impulse_ns[axis] / params.control.admittance.virtual_damping_nspm(axis), 0.01);
  }
}
