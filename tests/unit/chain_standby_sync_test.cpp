// Hot standby in lockstep (docs/failsafe.md, "Hot standby"): a backup's position stage that
// takes over the primary's published state continues exactly as the primary, bit for bit, also
// while the tilt limit binds (the command-filter compensation is part of that state); and a
// backup publishes only the steps whose state is the primary's (chain::StandbySync).
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "tandem/chain/stages.hpp"
#include "tandem/chain/standby_sync.hpp"
#include "tandem/config/config.hpp"

using namespace tandem;

namespace {
const std::string kRoot = TANDEM_SOURCE_DIR;

control::Params params() { return config::load_params(kRoot + "/config/default.yaml", {}); }

// Hovering at the origin, asked to be 5 m away: the tilt clamp and the limited command filter
// bind from the first steps, so the compensation builds up.
msg::Reference far_reference(long long step) {
  msg::Reference r;
  r.header.step = step;
  r.position_m = {5.0, -3.0, 1.5};
  r.phase = static_cast<uint8_t>(control::MissionPhase::interactive);
  return r;
}
msg::PlantState hovering(long long step) {
  msg::PlantState s;
  s.header.step = step;
  s.position_m = {0.0, 0.0, 1.5};
  return s;
}

bool same_bytes(const msg::AttitudeSetpoint& a, const msg::AttitudeSetpoint& b) {
  // Field by field (no padding): every double's bytes.
  auto eq = [](const auto& x, const auto& y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  return eq(a.thrust_n, b.thrust_n) && eq(a.attitude_cmd_rad, b.attitude_cmd_rad) &&
         eq(a.attitude_rate_cmd_radps, b.attitude_rate_cmd_radps) &&
         eq(a.attitude_accel_cmd_radps2, b.attitude_accel_cmd_radps2) && eq(a.attitude_des_rad, b.attitude_des_rad) &&
         eq(a.kv_hat, b.kv_hat) && eq(a.position_error_m, b.position_error_m);
}
}  // namespace

TEST(StandbyRestore, RestoredStageContinuesBitForBitWhileTheLimitsBind) {
  const control::Params p = params();
  chain::PositionStage primary(p);
  for (long long k = 0; k < 200; ++k) primary.step(far_reference(k), hovering(k));
  const msg::PositionCtrlState published = primary.published_state(199);
  ASSERT_EQ(published.header.step, 199);
  // The case needs the compensation: it is not zero here.
  ASSERT_FALSE(primary.controller_state().compensation_position_m.isZero());

  chain::PositionStage backup(p);   // fresh: K_v hat(0), filter at rest, no compensation
  backup.restore(published);
  for (long long k = 200; k < 260; ++k) {
    const msg::AttitudeSetpoint a = primary.step(far_reference(k), hovering(k));
    const msg::AttitudeSetpoint b = backup.step(far_reference(k), hovering(k));
    ASSERT_TRUE(same_bytes(a, b)) << "step " << k << ": thrust " << a.thrust_n << " vs " << b.thrust_n;
  }

  // Without the compensation the restored stage would not continue as the primary.
  chain::PositionStage partial(p);
  msg::PositionCtrlState without = primary.published_state(259);
  without.compensation_position_m = {0.0, 0.0, 0.0};
  without.compensation_velocity_mps = {0.0, 0.0, 0.0};
  partial.restore(without);
  EXPECT_FALSE(same_bytes(primary.step(far_reference(260), hovering(260)), partial.step(far_reference(260), hovering(260))));
}

TEST(StandbySync, InStepFromStepZeroAndAfterEveryConsecutiveStep) {
  chain::StandbySync sync;
  for (long long k = 0; k < 5; ++k) EXPECT_TRUE(sync.before_step(k, false)) << k;
  EXPECT_EQ(sync.withheld(), 0u);
}

TEST(StandbySync, LateStartIsOutOfStepUntilItTakesOverThePrimarysState) {
  chain::StandbySync sync;
  EXPECT_FALSE(sync.before_step(3, false));   // steps 0..2 were missed
  EXPECT_FALSE(sync.before_step(4, false));
  EXPECT_TRUE(sync.before_step(5, true));     // took over the primary's state after step 4
  EXPECT_TRUE(sync.before_step(6, false));    // and continues from it
  EXPECT_EQ(sync.withheld(), 2u);
}

TEST(StandbySync, MissedStepBreaksItUntilTheNextTakeOver) {
  chain::StandbySync sync;
  EXPECT_TRUE(sync.before_step(0, false));
  EXPECT_TRUE(sync.before_step(1, false));
  EXPECT_FALSE(sync.before_step(3, false));   // step 2 never came
  EXPECT_FALSE(sync.before_step(4, false));   // still from the state that missed it
  EXPECT_TRUE(sync.before_step(5, true));
  EXPECT_EQ(sync.withheld(), 2u);
}
