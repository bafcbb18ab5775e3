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
  EXPECT_EQ(tandem::msg::to_string(t[0].from), "normal");
  EXPECT_EQ(tandem::msg::to_string(t[0].to), "land-lost-uav");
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

TEST(LostUavLanding, ThePersonStillGuidesThePayloadHorizontallyAndTheDescentWaitsForThePush) {
  const control::Params p = defaults();
  chain::LostUavLanding landing(p);
  // The person pushes along x (the pitch axis, which keeps its authority around a held UAV):
  // the admittance's reference moves at 1 m/s.
  const auto pushed = [](long long k) {
    msg::Reference r = hover_reference(k);
    r.position_m[0] = 1.0 + 0.001 * static_cast<double>(k);
    r.velocity_mps[0] = 1.0;
    return r;
  };
  msg::Reference r;
  for (long long k = 0; k < 3000; ++k) {
    const msg::Reference person = pushed(k);
    r = landing.step(person, hovering(k, true));
    ASSERT_EQ(r.position_m[0], person.position_m[0]) << "step " << k;   // the person's path
    ASSERT_EQ(r.velocity_mps[0], person.velocity_mps[0]);
  }
  ASSERT_TRUE(landing.engaged());
  // While the person pushes faster than GuidedDescent's pause speed, the height holds.
  EXPECT_EQ(r.velocity_mps[2], 0.0);
  EXPECT_NEAR(r.position_m[2], 1.5, 1e-9);
  // Once the push is over, it descends.
  for (long long k = 3000; k < 6000; ++k) r = landing.step(hover_reference(k), hovering(k, true));
  EXPECT_NEAR(r.velocity_mps[2], -p.control.failsafe.emergency_descent_speed_mps, 1e-9);
  EXPECT_EQ(r.position_m[0], 1.0);
}

TEST(LostUavLanding, TheAxisWithoutAuthorityIsPulledTowardsThePersonsPathFromTheVehicle) {
  chain::LostUavLanding landing(defaults());
  // The person's reference along y (the beam's roll, almost no authority left for N = 2) is
  // 1 m ahead of the vehicle, at rest: the reference starts at the vehicle and accelerates
  // towards the person's path.
  msg::Reference person = hover_reference(0);
  person.position_m[1] = 3.0;
  const msg::Reference r = landing.step(person, hovering(0, true));
  EXPECT_EQ(r.position_m[1], 2.0);
  EXPECT_EQ(r.velocity_mps[1], 0.0);
  EXPECT_GT(r.accel_mps2[1], 0.0);
  EXPECT_EQ(r.position_m[0], person.position_m[0]);   // x keeps the person's (stiff axis)
}

TEST(LostUavLanding, AHeldThrustFarFromItsHoverShareComesToRestInsteadOfFollowing) {
  chain::LostUavLanding landing(defaults());
  msg::Reference r;
  for (long long k = 0; k < 3000; ++k) {
    msg::Reference person = hover_reference(k);
    person.position_m[0] = 1.0 + 0.001 * static_cast<double>(k);   // pushed along x at 1 m/s
    person.velocity_mps[0] = 1.0;
    msg::PlantState s = hovering(k, true);
    s.held_thrust_n[0] = 16.9;   // held in the climb's acceleration: 1 N above the hover share
    r = landing.step(person, s);
  }
  const auto t = landing.transitions().take();
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(tandem::msg::to_string(t[0].to), "land-lost-uav-at-rest");
  EXPECT_NE(t[0].reason.find("come to rest"), std::string::npos) << t[0].reason;
  // The reference came to rest near where it engaged (from 1 m/s, with the admittance's
  // M / C: about 0.6 m), not 3 m further with the push.
  EXPECT_LT(r.position_m[0], 1.0 + 0.7);
  EXPECT_LT(std::abs(r.velocity_mps[0]), 0.01);   // at rest, not at the push's 1 m/s
  EXPECT_LT(r.velocity_mps[2], 0.0);   // and descends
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
  EXPECT_EQ(tandem::msg::to_string(t[0].from), "land-lost-uav");
  EXPECT_EQ(tandem::msg::to_string(t[0].to), "normal");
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
