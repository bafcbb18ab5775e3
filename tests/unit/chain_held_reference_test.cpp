// Robust control under a push the reference does not follow (docs/control.md, "Saturation"):
// with the admittance's gate at 1000 N the reference never moves, as under every upstream
// failsafe, so every push is a disturbance the chain must hold. With the paper's pure laws the
// 3.5 N push along y (the beam's axis: roll carries the beam's 3.04 kg m^2) diverged; with the
// saturation-aware defaults every push below holds with a bounded error.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"

using namespace tandem;

namespace {
const std::string kRoot = TANDEM_SOURCE_DIR;

control::Params held_reference_params(std::vector<std::string> sets = {}) {
  sets.push_back("control.admittance.force_threshold_n=1000");
  return config::load_params(kRoot + "/config/default.yaml", sets);
}

/// Take-off, then one push at 6 s, hovering until 14 s.
control::Scenario one_push(const control::Vec3& force_n, double duration_s) {
  control::Scenario s;
  s.name = "held-push";
  s.duration_s = 14.0;
  s.forces.push_back({6.0, duration_s, force_n});
  return s;
}

struct Held {
  double max_error_m, max_tilt_deg;
  bool diverged;
};

Held fly(const control::Params& params, const control::Scenario& scenario) {
  const chain::FlightLog log = chain::simulate(params, scenario);
  const auto& s = log.summary();
  return {s.max_position_error_m, s.max_tilt_deg, s.diverged};
}
}  // namespace

// The case: 3.5 N along y for 1.5 s against a held reference.
TEST(HeldReference, LateralPushAlongTheBeamIsHeld) {
  const Held h = fly(held_reference_params(), one_push({0.0, 3.5, 0.0}, 1.5));
  EXPECT_FALSE(h.diverged);
  EXPECT_LT(h.max_tilt_deg, 30.0);
  EXPECT_LT(h.max_error_m, 0.5);
}

// Pushes up to 8 N horizontal in eight directions and 5 N up and down, each for 2 s.
TEST(HeldReference, PushesInEveryDirectionAreHeld) {
  const control::Params params = held_reference_params();
  for (int d = 0; d < 8; ++d) {
    const double a = d * control::kPi / 4.0;
    const Held h = fly(params, one_push({8.0 * std::cos(a), 8.0 * std::sin(a), 0.0}, 2.0));
    SCOPED_TRACE("8 N at " + std::to_string(45 * d) + " deg");
    EXPECT_FALSE(h.diverged);
    EXPECT_LT(h.max_tilt_deg, 30.0);
    EXPECT_LT(h.max_error_m, 1.0);
  }
  for (const double fz : {5.0, -5.0}) {
    const Held h = fly(params, one_push({0.0, 0.0, fz}, 2.0));
    SCOPED_TRACE("vertical " + std::to_string(fz) + " N");
    EXPECT_FALSE(h.diverged);
    EXPECT_LT(h.max_tilt_deg, 30.0);
    EXPECT_LT(h.max_error_m, 1.0);
  }
}

// The whole paper mission with the reference held: the divergence of the paper's laws (K_v hat
// 2.2 -> 198 in a second, +-12 000 N m of roll demand) is gone, and K_v hat stays in its bound.
TEST(HeldReference, PaperMissionDoesNotDiverge) {
  const control::Params params = held_reference_params();
  const control::Scenario scenario = config::load_scenario(kRoot + "/scenarios/paper-mission.yaml");
  const chain::FlightLog log = chain::simulate(params, scenario);
  const auto& s = log.summary();
  EXPECT_FALSE(s.diverged);
  EXPECT_FALSE(s.crashed);
  EXPECT_LT(s.max_tilt_deg, 30.0);
  EXPECT_LT(s.max_position_error_m, 1.0);
  ASSERT_TRUE(params.control.position.kv_max.has_value());
  for (int i = 0; i < 3; ++i) EXPECT_LE(s.kv_final[i], (*params.control.position.kv_max)[i]);
  ASSERT_TRUE(s.touchdown_speed_mps.has_value());
  EXPECT_LE(*s.touchdown_speed_mps, 0.5);
}

// A sequence: the mission's pushes back to back in alternating directions, reference held.
TEST(HeldReference, PushesInSequenceAreHeld) {
  control::Scenario s;
  s.name = "held-sequence";
  s.duration_s = 24.0;
  s.forces = {{5.0, 2.0, {8.0, 0.0, 0.0}}, {7.0, 2.0, {0.0, -8.0, 0.0}}, {9.0, 2.0, {-8.0, 0.0, 0.0}},
              {11.0, 2.0, {0.0, 8.0, 5.0}}, {13.0, 2.0, {5.6, 5.6, -5.0}}, {15.5, 1.5, {0.0, -3.5, 0.0}}};
  const Held h = fly(held_reference_params(), s);
  EXPECT_FALSE(h.diverged);
  EXPECT_LT(h.max_tilt_deg, 30.0);
  EXPECT_LT(h.max_error_m, 1.0);
}
