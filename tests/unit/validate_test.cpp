// Generic sample validation: finiteness and the bounds of each unit suffix.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <tuple>

#include "tandem/msg/messages.hpp"
#include "tandem/runtime/validate.hpp"

namespace msg = tandem::msg;
using tandem::runtime::first_non_finite;
using tandem::runtime::first_out_of_bounds;
using tandem::runtime::detail::unit_bound;

namespace {

template <class Tuple, std::size_t... I>
void expect_defaults_valid(std::index_sequence<I...>) {
  (
      [] {
        using T = std::tuple_element_t<I, Tuple>;
        const auto bad = first_out_of_bounds(T{});
        EXPECT_FALSE(bad) << T::kTypeName << ": " << bad.value_or("");
      }(),
      ...);
}

msg::PlantState hovering() {
  msg::PlantState s;
  s.header.seq = 12001;
  s.header.stamp_ns = 1'712'345'678'901'234'567;   // wall clock: far beyond any float bound, not checked
  s.header.step = 12000;
  s.time_s = 12.0;
  s.position_m = {1.2, -0.4, 2.0};
  s.velocity_mps = {0.3, 0.0, -0.05};
  s.attitude_rad = {0.02, -0.03, std::numbers::pi - 0.01};   // wrapped yaw near pi
  s.euler_rate_radps = {0.1, -0.2, 0.05};
  s.body_rate_radps = {0.1, -0.2, 0.05};
  s.accel_mps2 = {0.1, 0.2, -9.81};
  s.angular_accel_radps2 = {3.0, -2.0, 0.5};
  return s;
}

}  // namespace

TEST(FirstOutOfBounds, DefaultConstructedSamplesOfEveryTypeAreValid) {
  using All = msg::AllMessages;
  expect_defaults_valid<All>(std::make_index_sequence<std::tuple_size_v<All>>{});
}

TEST(FirstOutOfBounds, RealisticSamplesAreValid) {
  EXPECT_FALSE(first_out_of_bounds(hovering()));

  msg::RotorCmd r;
  r.uav_id = 2;
  r.rotor_speed_radps = {612.0, 598.5, 605.1, 1400.0};
  EXPECT_FALSE(first_out_of_bounds(r));

  msg::Reference ref;
  ref.position_m = {5.0, 2.0, 1.5};
  ref.velocity_mps = {0.4, 0.1, 0.0};
  ref.accel_mps2 = {0.2, 0.0, 0.0};
  ref.gated_force_n = {12.0, -3.0, 0.0};
  ref.gated_impulse_ns = {30.0, -4.0, 0.0};
  EXPECT_FALSE(first_out_of_bounds(ref));

  msg::AttitudeSetpoint sp;
  sp.thrust_n = 45.0;
  sp.attitude_cmd_rad = {0.1, -0.1, -3.0};
  sp.attitude_rate_cmd_radps = {1.0, 0.5, 0.0};
  sp.attitude_accel_cmd_radps2 = {40.0, -20.0, 0.0};
  sp.kv_hat = {1.0e6, 2.0, 3.0};   // no unit suffix: only finiteness matters
  EXPECT_FALSE(first_out_of_bounds(sp));

  msg::WrenchCmd w;
  w.thrust_n = 45.0;
  w.moment_nm = {0.3, -0.2, 0.01};
  w.sliding_surface = {-1e9, 0.0, 1e9};
  EXPECT_FALSE(first_out_of_bounds(w));

  msg::FtRaw ft;
  ft.force_n = {3.0, -2.0, 40.0};
  ft.torque_nm = {0.1, 0.2, -0.3};
  EXPECT_FALSE(first_out_of_bounds(ft));
}

TEST(FirstOutOfBounds, MessageNamesFieldValueAndBound) {
  msg::RotorCmd r;
  r.rotor_speed_radps = {600.0, 600.0, 1e12, 600.0};
  EXPECT_EQ(first_out_of_bounds(r).value_or(""),
            "rotor_speed_radps[2] = 1e+12 is out of bounds: expected |v| <= 10000 (rad/s)");

  auto s = hovering();
  s.velocity_mps[0] = -2000.0;
  s.accel_mps2[2] = 3e4;   // later field: the first one is reported
  EXPECT_EQ(first_out_of_bounds(s).value_or(""), "velocity_mps[0] = -2000 is out of bounds: expected |v| <= 1000 (m/s)");

  s = hovering();
  s.time_s = -0.001;
  EXPECT_EQ(first_out_of_bounds(s).value_or(""), "time_s = -0.001 is out of bounds: expected 0 <= v <= 1e+07 (s)");

  msg::AttitudeSetpoint sp;
  sp.kv_hat[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(first_out_of_bounds(sp).value_or(""),
            "kv_hat[1] = nan is out of bounds: expected a finite value (no bound for its unit)");

  sp = {};
  sp.attitude_des_rad[2] = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(first_out_of_bounds(sp).value_or(""),
            "attitude_des_rad[2] = -inf is out of bounds: expected |v| <= 1e+11 (rad: 1e4 rad/s for 1e7 s)");
}

// Angles are not wrapped: a vehicle that yaws or tumbles accumulates its angle, and such a state
// is physical however many turns it made (issue 13: with |v| <= 4 pi every consumer rejected
// every state once a spinning vehicle's yaw passed two turns).
TEST(FirstOutOfBounds, UnwrappedAnglesOfASpinningVehicleAreValid) {
  auto s = hovering();
  for (double turns : {2.0, 2.001, 10.0, 1e3, 1e6}) {
    s.attitude_rad = {0.1, -0.2, 2 * std::numbers::pi * turns};
    EXPECT_FALSE(first_out_of_bounds(s)) << "yaw after " << turns << " turns";
    s.attitude_rad = {-2 * std::numbers::pi * turns, 0.0, -2 * std::numbers::pi * turns};
    EXPECT_FALSE(first_out_of_bounds(s)) << "roll and yaw after " << -turns << " turns";
  }
  msg::AttitudeSetpoint sp;
  sp.attitude_cmd_rad = {0.0, 0.0, 5 * std::numbers::pi};
  sp.attitude_des_rad = {0.0, 0.0, -5 * std::numbers::pi};
  EXPECT_FALSE(first_out_of_bounds(sp));
}

// The angle bound is what the fastest rotation the rate bound allows accumulates over the longest
// time the time bound allows, so no state within the other bounds can reach it.
TEST(FirstOutOfBounds, AngleBoundIsTheLargestRateOverTheLongestTime) {
  const auto* rate = unit_bound("body_rate_radps");
  const auto* time = unit_bound("time_s");
  const auto* angle = unit_bound("attitude_rad");
  ASSERT_TRUE(rate && time && angle);
  EXPECT_EQ(angle->max, rate->max * time->max);
  EXPECT_EQ(angle->min, -angle->max);
  auto s = hovering();
  s.time_s = time->max;
  s.body_rate_radps = {0.0, 0.0, rate->max};
  s.euler_rate_radps = {0.0, 0.0, rate->max};
  s.attitude_rad = {0.0, 0.0, rate->max * s.time_s};
  EXPECT_FALSE(first_out_of_bounds(s));
  // Garbage is still caught: a corrupted angle far beyond any rotation.
  s.attitude_rad[2] = 1e12;
  EXPECT_EQ(first_out_of_bounds(s).value_or(""),
            "attitude_rad[2] = 1e+12 is out of bounds: expected |v| <= 1e+11 (rad: 1e4 rad/s for 1e7 s)");
}

// Each suffix's bound, just inside and just outside, in a real field with that suffix.
TEST(FirstOutOfBounds, EachUnitBound) {
  auto check = [](auto sample, auto set, double inside, double outside, const char* what) {
    set(sample, inside);
    EXPECT_FALSE(first_out_of_bounds(sample)) << what << " = " << inside;
    set(sample, outside);
    EXPECT_TRUE(first_out_of_bounds(sample)) << what << " = " << outside;
  };
  const double max_angle = 1e4 * 1e7;
  check(msg::PlantState{}, [](auto& s, double v) { s.position_m[1] = v; }, -1e4, -1.0001e4, "_m");
  check(msg::PlantState{}, [](auto& s, double v) { s.velocity_mps[1] = v; }, 1e3, 1.001e3, "_mps");
  check(msg::PlantState{}, [](auto& s, double v) { s.accel_mps2[1] = v; }, -1e4, -1.001e4, "_mps2");
  check(msg::PlantState{}, [](auto& s, double v) { s.attitude_rad[2] = v; }, max_angle, std::nextafter(max_angle, 2 * max_angle), "_rad");
  check(msg::PlantState{}, [](auto& s, double v) { s.body_rate_radps[0] = v; }, 1e4, 1.001e4, "_radps");
  check(msg::PlantState{}, [](auto& s, double v) { s.angular_accel_radps2[0] = v; }, -1e6, -1.001e6, "_radps2");
  check(msg::FtRaw{}, [](auto& s, double v) { s.force_n[0] = v; }, 1e5, 1.001e5, "_n");
  check(msg::FtRaw{}, [](auto& s, double v) { s.torque_nm[2] = v; }, -1e5, -1.001e5, "_nm");
  check(msg::Reference{}, [](auto& s, double v) { s.gated_impulse_ns[0] = v; }, 1e7, 1.001e7, "_ns");
  check(msg::PlantState{}, [](auto& s, double v) { s.time_s = v; }, 0.0, -1e-12, "_s");
  check(msg::PlantState{}, [](auto& s, double v) { s.time_s = v; }, 1e7, 1e12, "_s upper");
  check(msg::WrenchCmd{}, [](auto& s, double v) { s.sliding_surface[0] = v; }, 1e300,
        std::numeric_limits<double>::infinity(), "no suffix");
}

TEST(FirstOutOfBounds, SuffixTableMatchesTheLongestUnit) {
  auto suffix = [](const char* field) {
    const auto* b = unit_bound(field);
    return b ? std::string(b->suffix) : std::string("none");
  };
  EXPECT_EQ(suffix("attitude_accel_cmd_radps2"), "_radps2");
  EXPECT_EQ(suffix("rotor_speed_radps"), "_radps");
  EXPECT_EQ(suffix("attitude_rad"), "_rad");
  EXPECT_EQ(suffix("accel_mps2"), "_mps2");
  EXPECT_EQ(suffix("velocity_mps"), "_mps");
  EXPECT_EQ(suffix("position_m"), "_m");
  EXPECT_EQ(suffix("moment_nm"), "_nm");
  EXPECT_EQ(suffix("thrust_n"), "_n");
  EXPECT_EQ(suffix("gated_impulse_ns"), "_ns");
  EXPECT_EQ(suffix("time_s"), "_s");
  EXPECT_EQ(suffix("kv_hat"), "none");
  EXPECT_EQ(suffix("sliding_surface"), "none");
  EXPECT_EQ(suffix("_m"), "none");   // a suffix alone is not a field with a unit
}

TEST(FirstOutOfBounds, IntegerAndBoolFieldsAreNotChecked) {
  msg::Heartbeat hb;
  hb.samples_in = std::numeric_limits<uint64_t>::max();
  hb.header.stamp_ns = std::numeric_limits<int64_t>::max();
  EXPECT_FALSE(first_out_of_bounds(hb));
  auto s = hovering();
  s.header.step = -5;
  s.on_ground = true;
  EXPECT_FALSE(first_out_of_bounds(s));
}

TEST(FirstNonFinite, StillReportsOnlyNonFinite) {
  auto s = hovering();
  s.position_m[0] = 1e12;
  EXPECT_FALSE(first_non_finite(s));
  EXPECT_TRUE(first_out_of_bounds(s));
  s.position_m[0] = std::nan("");
  EXPECT_EQ(first_non_finite(s).value_or(""), "position_m[0] = nan");
}
