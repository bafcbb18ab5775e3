// chain::LostUavLanding: a held UAV in the state lands the mission; its return hands back.
#include "tandem/chain/lost_uav.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tandem/config/config.hpp"

namespace tandem {
namespace {

const std::string kRoot = TANDEM_SOURCE_DIR;
control::Params defaults() { return config::load_params(kRoot + "/config/default.yaml", {}); }

msg::Reference hover_reference(long long step) {
  msg::Reference r;
  r.header.step = step;
  r.phase = static_cast<std::uint8_t>(control::MissionPhase::interactive);
  r.position_m = {1.0, 2.0, 1.5};
  r.hold_point_m = r.position_m;
  return r;
}

msg::PlantState hovering(long long step, bool uav1_held) {
  msg::PlantState s;
  s.header.step = step;
  s.position_m = {1.0, 2.0, 1.5};
  if (uav1_held) {
    s.command_held[0] = true;
    s.held_thrust_n[0] = 15.9;
  }
  return s;
}

TEST(LostUavLanding, WithoutAHeldUavTheReferenceIsFlownUnchanged) {
  chain::LostUavLanding landing(defaults());
  for (long long k = 0; k < 100; ++k) {
    const msg::Reference r = hover_reference(k);
    EXPECT_EQ(landing.step(r, hovering(k, false)), r);
  }
  EXPECT_FALSE(landing.engaged());
  EXPECT_TRUE(landing.transitions().take().empty());
}

TEST(LostUavLanding, AHeldUavDescendsAtTheFailsafeSpeedAndLands) {
  const control::Params p = defaults();
  chain::LostUavLanding landing(p);
  const double v = p.control.failsafe.emergency_descent_speed_mps;
  msg::Reference r;
  long long k = 0;
  for (; k < 3000; ++k) r = landing.step(hover_reference(k), hovering(k, true));
  ASSERT_TRUE(landing.engaged());
  const auto t = landing.transitions().take();
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].step, 0);
  EXPECT_EQ(t[0].from, "normal");
  EXPECT_EQ(t[0].to, "land-lost-uav");
  EXPECT_NE(t[0].reason.find("uav 1"), std::string::npos) << t[0].reason;
  // After 3 s: at the descent speed (reached over 1 s), 2.5 s worth of it below 1.5 m.
  EXPECT_NEAR(r.velocity_mps[2], -v, 1e-9);
  EXPECT_NEAR(r.position_m[2], 1.5 - v * 2.5, 2e-3);
  EXPECT_EQ(r.phase, static_cast<std::uint8_t>(control::MissionPhase::landing));
  for (; k < 10000; ++k) r = landing.step(hover_reference(k), hovering(k, true));
  EXPECT_EQ(r.phase, static_cast<std::uint8_t>(control::MissionPhase::landed));
  EXPECT_LT(r.position_m[2], 0.0);
  EXPECT_EQ(r.velocity_mps[2], 0.0);
}

TEST(LostUavLanding, ItHandsBackWhenNoUavIsHeldAnyMore) {
  const control::Params p = defaults();
  chain::LostUavLanding landing(p);
  long long k = 0;
  for (; k < 2000; ++k) landing.step(hover_reference(k), hovering(k, true));
  landing.transitions().take();
  msg::Reference r = landing.step(hover_reference(k), hovering(k, false));
  const auto t = landing.transitions().take();
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].from, "land-lost-uav");
  EXPECT_EQ(t[0].to, "normal");
  // The first blended reference is still (nearly) the landing's: no step.
  EXPECT_LT(r.position_m[2], 1.5 - 0.3);
  double previous = r.position_m[2];
  for (++k; k < 2000 + p.control.failsafe.handback_blend_steps + 10; ++k) {
    r = landing.step(hover_reference(k), hovering(k, false));
    EXPECT_GE(r.position_m[2], previous - 1e-12);   // rises monotonically back
    EXPECT_LT(r.position_m[2] - previous, 0.01);    // smoothly: under 1 cm per step
    previous = r.position_m[2];
  }
  EXPECT_EQ(r, hover_reference(k - 1));
  EXPECT_FALSE(landing.engaged());
}

}  // namespace
}  // namespace tandem
