// The agents' local emergency controller flies around a held UAV: it contains the chain's
// attitude and allocator stages, which take the held UAVs from the plant state.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tandem/chain/emergency.hpp"
#include "tandem/config/config.hpp"

namespace tandem {
namespace {

const std::string kRoot = TANDEM_SOURCE_DIR;
control::Params defaults() { return config::load_params(kRoot + "/config/default.yaml", {}); }

msg::PlantState hover_state(bool uav1_held, double held_thrust_n) {
  msg::PlantState s;
  s.header.step = 10000;
  s.time_s = 10.0;
  s.position_m = {0.0, 0.0, 1.5};
  if (uav1_held) {
    s.command_held[0] = true;
    s.held_thrust_n[0] = held_thrust_n;
  }
  return s;
}

// UAV 1 frozen 1 N below its hover share: UAV 2 must make up the thrust and, with its own
// rotors, the roll that the offset thrust (1 m either side of the centre) would give.
TEST(EmergencyAroundHeldUav, TheLocalControllerOfUav2BalancesTheFrozenUav) {
  const control::Params p = defaults();
  const double weight = p.controller_model.total_mass_kg() * p.controller_model.gravity_mps2;
  const double held = 0.5 * weight - 1.0;

  chain::EmergencyController normal(p, 2), around(p, 2);
  const msg::PlantState free_state = hover_state(false, 0.0), held_state = hover_state(true, held);
  normal.engage(free_state);
  around.engage(held_state);
  const msg::Allocation a = normal.step(free_state, nullptr), b = around.step(held_state, nullptr);

  // Both UAVs fly: UAV 2 carries half the weight and no roll moment of its own.
  EXPECT_NEAR(a.thrust_n, 0.5 * weight, 0.5);
  EXPECT_LT(std::abs(a.moment_nm[0]), 0.1);
  // Around the frozen UAV: more thrust, and a positive roll moment of its own (tau_2x =
  // F_2 - F_1 for a level hover), within what its rotors at +-d can give.
  EXPECT_GT(b.thrust_n, a.thrust_n + 0.5);
  EXPECT_GT(b.moment_nm[0], 0.5);
  EXPECT_LT(b.moment_nm[0], 2.3);
  EXPECT_NEAR(b.moment_nm[0], b.thrust_n - held, 0.3);
  EXPECT_TRUE(std::isfinite(b.thrust_n));
}

}  // namespace
}  // namespace tandem
