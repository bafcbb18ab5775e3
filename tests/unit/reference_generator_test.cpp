// Mission reference: quintic take-off, admittance, optional quintic landing (ERRATA E14, E18).
#include "tandem/control/reference_generator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace tc = tandem::control;
using tc::Vec3;

namespace {

constexpr double kDt = 1e-3;

tc::Scenario basic_scenario() {
  tc::Scenario s;
  s.name = "test";
  s.duration_s = 20.0;
  s.initial_position_m = Vec3(0.5, -0.3, 0.0);
  s.takeoff.altitude_m = 1.5;
  s.takeoff.duration_s = 4.0;
  return s;
}

// Minimum-jerk blend written out independently of the library's profile.
double blend(double tau) { return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau)); }
double blend_rate(double tau) { return 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau); }
double blend_accel(double tau) { return 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau); }

}  // namespace

TEST(ReferenceGenerator, InitialStateIsOnTheGroundWithAdmittanceAtTheHoldPoint) {
  const tc::ReferenceGenerator gen(basic_scenario(), tc::AdmittanceParams{}, kDt);
  const tc::ReferenceState st = gen.initial_state();
  EXPECT_EQ(st.phase, tc::MissionPhase::ground);
  EXPECT_EQ(st.admittance.hold_point_m, Vec3(0.5, -0.3, 1.5));
  EXPECT_EQ(st.admittance.position_m, Vec3(0.5, -0.3, 1.5));
  // A step before the start stays on the ground.
  tc::ReferenceState s2 = st;
  const auto out = gen.step(s2, -1, Vec3::Zero());
  EXPECT_EQ(out.phase, tc::MissionPhase::ground);
  EXPECT_EQ(out.position_m, Vec3(0.5, -0.3, 0.0));
}

TEST(ReferenceGenerator, TakeoffFollowsTheQuintic) {
  tc::Scenario sc = basic_scenario();
  sc.initial_position_m.z() = 0.2;   // take-off from a raised platform
  const tc::ReferenceGenerator gen(sc, tc::AdmittanceParams{}, kDt);
  tc::ReferenceState st = gen.initial_state();
  const double T = 4.0, dz = 1.5 - 0.2;
  for (long long k = 0; k < 4000; ++k) {
    // A strong push during take-off must be ignored.
    const auto out = gen.step(st, k, Vec3(10.0, 0.0, 0.0));
    ASSERT_EQ(out.phase, tc::MissionPhase::takeoff) << k;
    const double tau = k * kDt / T;
    EXPECT_NEAR(out.position_m.z(), 0.2 + dz * blend(tau), 1e-12);
    EXPECT_NEAR(out.velocity_mps.z(), dz * blend_rate(tau) / T, 1e-12);
    EXPECT_NEAR(out.accel_mps2.z(), dz * blend_accel(tau) / (T * T), 1e-12);
    EXPECT_EQ(out.position_m.x(), 0.5);
    EXPECT_EQ(out.position_m.y(), -0.3);
    EXPECT_EQ(out.velocity_mps.x(), 0.0);
    EXPECT_EQ(out.gated_force_n, Vec3::Zero());
  }
  EXPECT_EQ(st.admittance.gated_impulse_ns, Vec3::Zero());
  // First interactive step: at rest at the hold point, continuous with the end of the climb.
  const auto out = gen.step(st, 4000, Vec3::Zero());
  EXPECT_EQ(out.phase, tc::MissionPhase::interactive);
  EXPECT_EQ(out.position_m, Vec3(0.5, -0.3, 1.5));
  EXPECT_EQ(out.velocity_mps, Vec3::Zero());
  EXPECT_EQ(out.accel_mps2, Vec3::Zero());
}

TEST(ReferenceGenerator, PhaseBoundariesAreRoundedToWholeSteps) {
  tc::Scenario sc = basic_scenario();
  sc.takeoff.duration_s = 0.0016;           // 1.6 steps -> 2
  sc.landing = tc::LandingSpec{0.0054, 0.0031};   // starts at step 5, lasts 3 steps
  const tc::ReferenceGenerator gen(sc, tc::AdmittanceParams{}, kDt);
  tc::ReferenceState st = gen.initial_state();
  const tc::MissionPhase expected[] = {
      tc::MissionPhase::takeoff,     tc::MissionPhase::takeoff,     tc::MissionPhase::interactive,
      tc::MissionPhase::interactive, tc::MissionPhase::interactive, tc::MissionPhase::landing,
      tc::MissionPhase::landing,     tc::MissionPhase::landing,     tc::MissionPhase::landed,
      tc::MissionPhase::landed};
  for (long long k = 0; k < 10; ++k) {
    const auto out = gen.step(st, k, Vec3::Zero());
    EXPECT_EQ(out.phase, expected[k]) << "step " << k;
    EXPECT_EQ(st.phase, expected[k]) << "step " << k;
  }
}

TEST(ReferenceGenerator, InteractiveResponseEqualsTheAdmittanceAlone) {
  tc::Scenario sc = basic_scenario();
  sc.forces = {{5.0, 1.0, Vec3(8.0, 0.0, 0.0)},
               {6.5, 0.7, Vec3(0.0, -5.0, 3.0)},
               {8.0, 0.5, Vec3(0.3, 0.2, 0.0)}};   // below the threshold
  tc::AdmittanceParams ap;
  ap.virtual_stiffness_npm = Vec3(0.0, 0.5, 2.0);
  const tc::ReferenceGenerator gen(sc, ap, kDt);
  const tc::Admittance alone(ap, kDt);
  tc::AdmittanceState a = tc::Admittance::at_rest(Vec3(0.5, -0.3, 1.5));
  tc::ReferenceState st = gen.initial_state();
  for (long long k = 0; k < 4000; ++k) gen.step(st, k, sc.human_force_at_step(k, kDt));
  for (long long k = 4000; k < 20000; ++k) {
    const Vec3 f = sc.human_force_at_step(k, kDt);
    const auto out = gen.step(st, k, f);
    ASSERT_EQ(out.phase, tc::MissionPhase::interactive);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(out.position_m[i], a.position_m[i], 1e-12);
      EXPECT_NEAR(out.velocity_mps[i], a.velocity_mps[i], 1e-12);
      EXPECT_NEAR(out.accel_mps2[i], alone.acceleration(a)[i], 1e-12);
      EXPECT_EQ(out.gated_force_n[i], alone.gate(f)[i]);
    }
    alone.advance(a, f);
  }
  // The push moved the reference and the impulse was booked: 8 N for 1 s, and (-5, 3) N for
  // 0.7 s; the weak pulse was gated out.
  EXPECT_GT(st.admittance.position_m.x() - 0.5, 1.0);
  EXPECT_NEAR(st.admittance.gated_impulse_ns.x(), 8.0, 1e-9);
  EXPECT_NEAR(st.admittance.gated_impulse_ns.y(), -3.5, 1e-9);
  EXPECT_NEAR(st.admittance.gated_impulse_ns.z(), 2.1, 1e-9);
}

TEST(ReferenceGenerator, LandingReachesTheGroundAtRest) {
  tc::Scenario sc = basic_scenario();
  sc.forces = {{5.0, 1.0, Vec3(6.0, 0.0, 2.0)},
               {10.5, 1.0, Vec3(10.0, 10.0, 0.0)}};   // during the landing: ignored
  sc.landing = tc::LandingSpec{10.0, 3.0};
  const tc::ReferenceGenerator gen(sc, tc::AdmittanceParams{}, kDt);
  tc::ReferenceState st = gen.initial_state();
  Vec3 last_interactive = Vec3::Zero();
  for (long long k = 0; k < 10000; ++k) {
    const auto out = gen.step(st, k, sc.human_force_at_step(k, kDt));
    last_interactive = out.position_m;
  }
  // Where the admittance stands at the landing step (one advance after the last output).
  const Vec3 start = st.admittance.position_m;
  EXPECT_GT(start.x() - 0.5, 1.0);
  EXPECT_GT(start.z(), 1.5);   // the upward part of the push raised the hold altitude
  EXPECT_LT((start - last_interactive).norm(), 1e-3);   // continuous hand-over

  // During landing the human force is ignored; x and y keep following the admittance with zero
  // input (an independent admittance started from the same state), z follows the quintic down
  // to the target below the ground.
  const double T = 3.0;
  const double target_z = -sc.landing->target_below_ground_m;
  const tc::Admittance alone(tc::AdmittanceParams{}, kDt);
  tc::AdmittanceState free_state = st.admittance;
  for (long long k = 10000; k < 13000; ++k) {
    const auto out = gen.step(st, k, sc.human_force_at_step(k, kDt));
    ASSERT_EQ(out.phase, tc::MissionPhase::landing) << k;
    const double tau = (k - 10000) * kDt / T;
    EXPECT_EQ(out.position_m.x(), free_state.position_m.x());
    EXPECT_EQ(out.position_m.y(), free_state.position_m.y());
    EXPECT_EQ(out.velocity_mps.x(), free_state.velocity_mps.x());
    alone.advance(free_state, Vec3::Zero());
    EXPECT_NEAR(out.position_m.z(), start.z() + (target_z - start.z()) * blend(tau), 1e-12);
    EXPECT_NEAR(out.velocity_mps.z(), (target_z - start.z()) * blend_rate(tau) / T, 1e-12);
    EXPECT_EQ(out.gated_force_n, Vec3::Zero());
  }
  EXPECT_EQ(st.landing_start_m, start);
  tc::ReferenceOutput out;
  for (long long k = 13000; k < 25000; ++k) {
    out = gen.step(st, k, Vec3::Zero());
    ASSERT_EQ(out.phase, tc::MissionPhase::landed) << k;
    ASSERT_EQ(out.position_m.z(), target_z);
    ASSERT_EQ(out.velocity_mps.z(), 0.0);
  }
  // The horizontal reference came smoothly to rest: no further motion and no jump.
  EXPECT_LT(out.velocity_mps.norm(), 1e-6);
  EXPECT_LT(out.accel_mps2.norm(), 1e-6);
}

TEST(ReferenceGenerator, WithoutLandingStaysInteractive) {
  const tc::ReferenceGenerator gen(basic_scenario(), tc::AdmittanceParams{}, kDt);
  tc::ReferenceState st = gen.initial_state();
  for (long long k = 0; k < 100000; ++k) {
    const auto out = gen.step(st, k, Vec3::Zero());
    if (k >= 4000) {
      ASSERT_EQ(out.phase, tc::MissionPhase::interactive) << k;
    }
  }
  EXPECT_EQ(st.admittance.position_m, Vec3(0.5, -0.3, 1.5));
}

TEST(ReferenceGenerator, RejectsInvalidScenarios) {
  tc::Scenario sc = basic_scenario();
  sc.landing = tc::LandingSpec{2.0, 3.0};   // before the end of the take-off
  EXPECT_THROW(tc::ReferenceGenerator(sc, tc::AdmittanceParams{}, kDt), std::invalid_argument);
  sc = basic_scenario();
  sc.takeoff.duration_s = -1.0;
  EXPECT_THROW(tc::ReferenceGenerator(sc, tc::AdmittanceParams{}, kDt), std::invalid_argument);
  sc = basic_scenario();
  sc.landing = tc::LandingSpec{10.0, -1.0};
  EXPECT_THROW(tc::ReferenceGenerator(sc, tc::AdmittanceParams{}, kDt), std::invalid_argument);
  EXPECT_THROW(tc::ReferenceGenerator(basic_scenario(), tc::AdmittanceParams{}, 0.0),
               std::invalid_argument);
}

TEST(ReferenceGenerator, ReanchorFollowsTheMeasuredMotionOnlyInTheAdmittancePhases) {
  const tc::ReferenceGenerator gen(basic_scenario(), tc::AdmittanceParams{}, kDt);
  tc::ReferenceState st = gen.initial_state();
  const long long takeoff_steps = std::llround(basic_scenario().takeoff.duration_s / kDt);
  gen.step(st, 0, tc::Vec3::Zero());   // take-off: the clock drives it, re-anchoring does nothing
  const tc::ReferenceState during_takeoff = st;
  gen.reanchor(st, 0, tc::Vec3(5, 5, 5), tc::Vec3(1, 1, 1));
  EXPECT_EQ(st.admittance.position_m, during_takeoff.admittance.position_m);
  // Interactive: push for a while, then re-anchor to a measured state elsewhere.
  long long k = takeoff_steps;
  for (; k < takeoff_steps + 500; ++k) gen.step(st, k, tc::Vec3(6.0, 0.0, 0.0));
  ASSERT_GT(st.admittance.filtered_force_n.x(), 1.0);
  const tc::Vec3 hold = st.admittance.hold_point_m;
  const tc::Vec3 filtered_before = st.admittance.filtered_force_n;
  gen.reanchor(st, k, tc::Vec3(0.3, -0.2, 1.4), tc::Vec3(0.0, 0.0, 0.0));
  EXPECT_EQ(st.admittance.position_m, tc::Vec3(0.3, -0.2, 1.4));
  EXPECT_EQ(st.admittance.velocity_mps, tc::Vec3::Zero());
  // The push's filtered force is kept: the failsafes followed the person with the same force,
  // and the returning chain continues that push.
  EXPECT_EQ(st.admittance.filtered_force_n, filtered_before);
  EXPECT_EQ(st.admittance.hold_point_m, hold);
  // The next reference starts exactly there, with the push's acceleration going on.
  const tc::ReferenceOutput r = gen.step(st, k, tc::Vec3(6.0, 0.0, 0.0));
  EXPECT_EQ(r.position_m, tc::Vec3(0.3, -0.2, 1.4));
  EXPECT_EQ(r.velocity_mps, tc::Vec3::Zero());
  EXPECT_NEAR(r.accel_mps2.x(), filtered_before.x() / tc::AdmittanceParams{}.virtual_mass_kg.x(), 1e-12);
  // A non-finite measurement keeps the last good state.
  const tc::ReferenceState before = st;
  gen.reanchor(st, k, tc::Vec3(std::nan(""), 0, 0), tc::Vec3::Zero());
  EXPECT_EQ(st.admittance.position_m, before.admittance.position_m);
}

// While landing, re-anchoring starts the landing's height profile again from the measured
// height (a failsafe that held the height hands back a vehicle above the mission's profile):
// the next reference starts there at rest, and descends with the landing's whole duration.
TEST(ReferenceGenerator, ReanchorWhileLandingReplansTheHeightProfile) {
  tc::Scenario sc = basic_scenario();
  sc.landing = tc::LandingSpec{10.0, 3.0};
  const tc::ReferenceGenerator gen(sc, tc::AdmittanceParams{}, kDt);
  tc::ReferenceState st = gen.initial_state();
  const long long landing_start = std::llround(10.0 / kDt), landing_steps = std::llround(3.0 / kDt);
  long long k = 0;
  for (; k < landing_start + 1000; ++k) gen.step(st, k, tc::Vec3::Zero());
  ASSERT_EQ(st.phase, tc::MissionPhase::landing);
  tc::ReferenceState copy = st;
  const double nominal_z = gen.step(copy, k, tc::Vec3::Zero()).position_m.z();
  ASSERT_LT(nominal_z, 1.4) << "a third into the landing, the profile has come down";
  gen.reanchor(st, k, tc::Vec3(0.5, -0.3, 1.5), tc::Vec3::Zero());
  const long long replanned = k;
  const tc::ReferenceOutput r = gen.step(st, k, tc::Vec3::Zero());
  EXPECT_NEAR(r.position_m.z(), 1.5, 1e-12);
  EXPECT_NEAR(r.velocity_mps.z(), 0.0, 1e-12);
  tc::ReferenceOutput last;
  double fastest = 0.0;
  for (++k; k < replanned + landing_steps; ++k) {
    last = gen.step(st, k, tc::Vec3::Zero());
    fastest = std::max(fastest, -last.velocity_mps.z());
    ASSERT_EQ(last.phase, tc::MissionPhase::landing) << k;
  }
  // The mission's own landing speed for this height: 1.875 dz / T at the quintic's middle.
  const double target_z = -sc.landing->target_below_ground_m;
  EXPECT_NEAR(fastest, 1.875 * (1.5 - target_z) / 3.0, 1e-3);
  last = gen.step(st, k, tc::Vec3::Zero());
  EXPECT_EQ(last.phase, tc::MissionPhase::landed);
  EXPECT_EQ(last.position_m.z(), target_z);
}
