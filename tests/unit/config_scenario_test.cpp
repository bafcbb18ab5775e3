// Scenario loading: the shipped scenarios, optional keys, every rejection, round trip.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "tandem/config/config.hpp"

namespace {

namespace c = tandem::control;
namespace fs = std::filesystem;
using tandem::config::ConfigError;
using tandem::config::load_scenario;
using tandem::config::scenario_from_yaml;
using tandem::config::scenario_to_yaml;

const fs::path kScenarios = fs::path(TANDEM_SOURCE_DIR) / "scenarios";

const std::string kMinimal =
    "name: minimal\nduration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n";

void expect_scenario_eq(const c::Scenario& a, const c::Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.duration_s, b.duration_s);
  EXPECT_EQ(a.initial_position_m, b.initial_position_m);
  EXPECT_EQ(a.takeoff.altitude_m, b.takeoff.altitude_m);
  EXPECT_EQ(a.takeoff.duration_s, b.takeoff.duration_s);
  ASSERT_EQ(a.forces.size(), b.forces.size());
  for (std::size_t i = 0; i < a.forces.size(); ++i) {
    EXPECT_EQ(a.forces[i].start_s, b.forces[i].start_s) << i;
    EXPECT_EQ(a.forces[i].duration_s, b.forces[i].duration_s) << i;
    EXPECT_EQ(a.forces[i].force_n, b.forces[i].force_n) << i;
  }
  ASSERT_EQ(a.landing.has_value(), b.landing.has_value());
  if (a.landing) {
    EXPECT_EQ(a.landing->start_s, b.landing->start_s);
    EXPECT_EQ(a.landing->duration_s, b.landing->duration_s);
  }
}

ConfigError expect_error(const std::string& yaml, const std::vector<std::string>& parts) {
  try {
    scenario_from_yaml(yaml, "scenario.yaml");
  } catch (const ConfigError& e) {
    for (const std::string& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "message: " << e.what() << "\nlacks: " << part;
    return e;
  }
  ADD_FAILURE() << "no ConfigError for:\n" << yaml;
  return ConfigError("", "", "");
}

std::string with_forces(const std::string& forces) { return kMinimal + "forces:\n" + forces; }

// ---- accepted --------------------------------------------------------------------------------

TEST(ConfigScenario, ShippedScenariosLoad) {
  for (const std::string name : {"hover", "push-x", "push-y", "push-up", "paper-mission"}) {
    const c::Scenario s = load_scenario(kScenarios / (name + ".yaml"));
    EXPECT_EQ(s.name, name);
    EXPECT_EQ(s.takeoff.altitude_m, 1.5);
    EXPECT_EQ(s.takeoff.duration_s, 4.0);
    for (const c::ForcePulse& f : s.forces) EXPECT_LE(f.force_n.norm(), 5.0) << name;
  }
}

TEST(ConfigScenario, PushXIsFourNewtonsForTwoSecondsAtSix) {
  const c::Scenario s = load_scenario(kScenarios / "push-x.yaml");
  EXPECT_EQ(s.duration_s, 25.0);
  ASSERT_EQ(s.forces.size(), 1u);
  EXPECT_EQ(s.forces[0].start_s, 6.0);
  EXPECT_EQ(s.forces[0].duration_s, 2.0);
  EXPECT_EQ(s.forces[0].force_n, c::Vec3(4, 0, 0));
  EXPECT_FALSE(s.landing.has_value());
}

TEST(ConfigScenario, HoverHasTwentySecondsWithoutForce) {
  const c::Scenario s = load_scenario(kScenarios / "hover.yaml");
  EXPECT_TRUE(s.forces.empty());
  EXPECT_GE(s.duration_s - s.takeoff.duration_s, 20.0);
}

TEST(ConfigScenario, PaperMissionPushesUpThenZigzagsThenLands) {
  const c::Scenario s = load_scenario(kScenarios / "paper-mission.yaml");
  ASSERT_GE(s.forces.size(), 5u);
  EXPECT_GT(s.forces[0].force_n.z(), 0.0);
  EXPECT_GE(s.forces[0].start_s, s.takeoff.duration_s);
  bool pushes_y_both_ways[2] = {false, false};
  for (std::size_t i = 1; i < s.forces.size(); ++i) {
    EXPECT_EQ(s.forces[i].force_n.z(), 0.0);
    if (s.forces[i].force_n.y() > 0) pushes_y_both_ways[0] = true;
    if (s.forces[i].force_n.y() < 0) pushes_y_both_ways[1] = true;
    // Room to settle: at least 3 s between the end of a pulse and the next.
    EXPECT_GE(s.forces[i].start_s - (s.forces[i - 1].start_s + s.forces[i - 1].duration_s), 3.0);
  }
  EXPECT_TRUE(pushes_y_both_ways[0] && pushes_y_both_ways[1]);
  ASSERT_TRUE(s.landing.has_value());
  EXPECT_GT(s.landing->start_s, s.forces.back().start_s + s.forces.back().duration_s);
}

TEST(ConfigScenario, OptionalKeysTakeDefaults) {
  const c::Scenario s = scenario_from_yaml(kMinimal, "scenario.yaml");
  EXPECT_EQ(s.name, "minimal");
  EXPECT_EQ(s.duration_s, 10.0);
  EXPECT_EQ(s.initial_position_m, c::Vec3::Zero());
  EXPECT_TRUE(s.forces.empty());
  EXPECT_FALSE(s.landing.has_value());
}

TEST(ConfigScenario, AllKeysAreRead) {
  const c::Scenario s = scenario_from_yaml(
      "name: full\nduration_s: 30\ninitial_position_m: [1, 2, 0.5]\n"
      "takeoff: {altitude_m: 2, duration_s: 3}\n"
      "forces:\n  - {start_s: 5, duration_s: 1, force_n: [1, -2, 3]}\n"
      "  - {start_s: 8, duration_s: 0, force_n: [0, 0, 0]}\n"
      "landing: {start_s: 20, duration_s: 4}\n",
      "scenario.yaml");
  EXPECT_EQ(s.initial_position_m, c::Vec3(1, 2, 0.5));
  EXPECT_EQ(s.takeoff.altitude_m, 2.0);
  ASSERT_EQ(s.forces.size(), 2u);
  EXPECT_EQ(s.forces[0].force_n, c::Vec3(1, -2, 3));
  EXPECT_EQ(s.forces[1].duration_s, 0.0);
  ASSERT_TRUE(s.landing.has_value());
  EXPECT_EQ(s.landing->start_s, 20.0);
}

TEST(ConfigScenario, NullLandingMeansNone) {
  EXPECT_FALSE(scenario_from_yaml(kMinimal + "landing: null\n", "s.yaml").landing.has_value());
}

TEST(ConfigScenario, BoundaryTimesAreAccepted) {
  // A pulse may end exactly at the end of the run; landing may start as take-off ends.
  const c::Scenario s = scenario_from_yaml(
      with_forces("  - {start_s: 0, duration_s: 10, force_n: [1, 0, 0]}\n") +
          "landing: {start_s: 4, duration_s: 6}\n",
      "s.yaml");
  EXPECT_EQ(s.forces[0].duration_s, 10.0);
  EXPECT_EQ(s.landing->start_s, 4.0);
}

// ---- rejected: missing and unknown keys ----------------------------------------------------

TEST(ConfigScenario, MissingRequiredKeysAreRejected) {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"duration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n", "name"},
      {"name: x\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n", "duration_s"},
      {"name: x\nduration_s: 10\n", "takeoff"},
      {"name: x\nduration_s: 10\ntakeoff: {duration_s: 4}\n", "takeoff.altitude_m"},
      {"name: x\nduration_s: 10\ntakeoff: {altitude_m: 1.5}\n", "takeoff.duration_s"},
      {"name: x\nduration_s: 10\ntakeoff:\n", "takeoff.altitude_m"},
      {with_forces("  - {duration_s: 1, force_n: [1, 0, 0]}\n"), "forces[0].start_s"},
      {with_forces("  - {start_s: 5, force_n: [1, 0, 0]}\n"), "forces[0].duration_s"},
      {with_forces("  - {start_s: 5, duration_s: 1, force_n: [1, 0, 0]}\n"
                   "  - {start_s: 7, duration_s: 1}\n"),
       "forces[1].force_n"},
      {kMinimal + "landing: {duration_s: 4}\n", "landing.start_s"},
      {kMinimal + "landing: {start_s: 5}\n", "landing.duration_s"},
      {"", "name"},
  };
  for (const auto& [yaml, key] : cases) {
    const ConfigError e = expect_error(yaml, {"scenario.yaml: missing key '" + key + "': expected "});
    EXPECT_EQ(e.key(), key);
  }
}

TEST(ConfigScenario, MissingKeyMessageSaysWhatIsExpected) {
  EXPECT_STREQ(expect_error("name: x\nduration_s: 10\ntakeoff: {duration_s: 4}\n", {}).what(),
               "scenario.yaml: missing key 'takeoff.altitude_m': expected a number (metres)");
}

TEST(ConfigScenario, UnknownKeysAreRejectedAtEveryLevel) {
  EXPECT_STREQ(expect_error(with_forces("  - {start_s: 5, duration_s: 1, force_n: [1, 0, 0]}\n"
                                        "  - {strt_s: 7, duration_s: 1, force_n: [1, 0, 0]}\n"),
                            {})
                   .what(),
               "scenario.yaml: unknown key 'forces[1].strt_s': expected one of start_s, "
               "duration_s, force_n");
  expect_error(kMinimal + "nme: y\n",
               {"scenario.yaml: unknown key 'nme': expected one of name, duration_s, "
                "initial_position_m, takeoff, forces, landing"});
  expect_error("name: x\nduration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 4, alt: 2}\n",
               {"unknown key 'takeoff.alt': expected one of altitude_m, duration_s"});
  expect_error(kMinimal + "landing: {start_s: 5, duration_s: 4, speed: 1}\n",
               {"unknown key 'landing.speed'"});
  expect_error(kMinimal + "name: again\n", {"duplicate key 'name'"});
}

// ---- rejected: types, non-finite, ranges -----------------------------------------------------

TEST(ConfigScenario, WrongTypesAreRejected) {
  expect_error("name: x\nduration_s: abc\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n",
               {"scenario.yaml: key 'duration_s': value 'abc' is not a number",
                "expected a number > 0 (s)"});
  expect_error("name: [a]\nduration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n",
               {"key 'name': value [a] is not a string"});
  expect_error("name: ''\nduration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n",
               {"key 'name': value '' is empty: expected a non-empty string"});
  expect_error(kMinimal + "forces: {start_s: 1}\n",
               {"key 'forces': value {start_s: 1} is not a list"});
  expect_error(kMinimal + "forces:\n  - 3\n", {"key 'forces[0]': value 3 is not a mapping"});
  expect_error(with_forces("  - {start_s: 5, duration_s: 1, force_n: [1, 0]}\n"),
               {"key 'forces[0].force_n': value [1, 0] has 2 elements",
                "expected a list of 3 numbers (N)"});
  expect_error(kMinimal + "initial_position_m: 0\n",
               {"key 'initial_position_m': value 0 is not a list"});
  expect_error("name: x\nduration_s: 10\ntakeoff: 1.5\n",
               {"key 'takeoff': value 1.5 is not a mapping"});
  expect_error(kMinimal + "landing: 20\n", {"key 'landing': value 20 is not a mapping"});
}

TEST(ConfigScenario, NonFiniteValuesAreRejected) {
  expect_error(with_forces("  - {start_s: 5, duration_s: 1, force_n: [.nan, 0, 0]}\n"),
               {"key 'forces[0].force_n[0]': value .nan is not finite"});
  expect_error("name: x\nduration_s: .inf\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n",
               {"key 'duration_s': value .inf is not finite"});
  expect_error(kMinimal + "initial_position_m: [0, -.inf, 0]\n",
               {"key 'initial_position_m[1]': value -.inf is not finite"});
}

TEST(ConfigScenario, OutOfRangeValuesAreRejected) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases{
      {"name: x\nduration_s: 0\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n",
       {"key 'duration_s': value 0 is out of range: expected a number > 0 (s)"}},
      {"name: x\nduration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 0}\n",
       {"key 'takeoff.duration_s': value 0 is out of range"}},
      {"name: x\nduration_s: 3\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n",
       {"key 'takeoff.duration_s': value 4 ends after duration_s (3 s)"}},
      {"name: x\nduration_s: 10\ntakeoff: {altitude_m: 0, duration_s: 4}\n",
       {"key 'takeoff.altitude_m': value 0 is not above the initial altitude",
        "expected a number > 0 (metres)"}},
      {kMinimal + "initial_position_m: [0, 0, 2]\n",
       {"key 'takeoff.altitude_m': value 1.5 is not above the initial altitude "
        "initial_position_m[2] (2)",
        "expected a number > 2 (metres)"}},
      {with_forces("  - {start_s: -1, duration_s: 1, force_n: [1, 0, 0]}\n"),
       {"key 'forces[0].start_s': value -1 is out of range: expected a number >= 0 (s)"}},
      {with_forces("  - {start_s: 1, duration_s: -0.5, force_n: [1, 0, 0]}\n"),
       {"key 'forces[0].duration_s': value -0.5 is out of range"}},
      {with_forces("  - {start_s: 10, duration_s: 0, force_n: [1, 0, 0]}\n"),
       {"key 'forces[0].start_s': value 10 is not before duration_s (10 s)",
        "expected a number in [0, 10) (s)"}},
      {with_forces("  - {start_s: 1, duration_s: 1, force_n: [1, 0, 0]}\n"
                   "  - {start_s: 8, duration_s: 3, force_n: [1, 0, 0]}\n"),
       {"key 'forces[1].duration_s': value 3 makes the pulse end at 11 s, after duration_s "
        "(10 s)",
        "expected a number in [0, 2] (s)"}},
      {kMinimal + "landing: {start_s: 3, duration_s: 2}\n",
       {"key 'landing.start_s': value 3 is before the take-off ends (4 s)"}},
      {kMinimal + "landing: {start_s: 8, duration_s: 4}\n",
       {"key 'landing.duration_s': value 4 makes the landing end at 12 s, after duration_s "
        "(10 s)"}},
      {kMinimal + "landing: {start_s: 10, duration_s: 1}\n",
       {"key 'landing.start_s': value 10 is not before duration_s (10 s)"}},
      {kMinimal + "landing: {start_s: 5, duration_s: 0}\n",
       {"key 'landing.duration_s': value 0 is out of range: expected a number > 0 (s)"}},
  };
  for (const auto& [yaml, parts] : cases) {
    std::vector<std::string> all{"scenario.yaml: "};
    all.insert(all.end(), parts.begin(), parts.end());
    expect_error(yaml, all);
  }
}

TEST(ConfigScenario, FileErrorsNameThePath) {
  const fs::path dir = fs::temp_directory_path() / "tandem_config_scenario_test";
  fs::create_directories(dir);
  const fs::path file = dir / "scenario.yaml";
  std::ofstream(file) << "name: x\nduration_s: 10\ntakeoff: {altitude_m: 1.5, duration_s: 4}\n"
                         "forces:\n  - {strt_s: 7, duration_s: 1, force_n: [1, 0, 0]}\n";
  try {
    load_scenario(file);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              file.string() + ": unknown key 'forces[0].strt_s': expected one of start_s, "
                              "duration_s, force_n");
    EXPECT_EQ(e.source(), file.string());
    EXPECT_EQ(e.key(), "forces[0].strt_s");
  }
  EXPECT_THROW(load_scenario(dir / "absent.yaml"), ConfigError);
}

// ---- round trip ------------------------------------------------------------------------------

TEST(ConfigScenario, ShippedScenariosRoundTrip) {
  for (const std::string name : {"hover", "push-x", "push-y", "push-up", "paper-mission"}) {
    const c::Scenario s = load_scenario(kScenarios / (name + ".yaml"));
    const std::string dumped = scenario_to_yaml(s);
    const c::Scenario back = scenario_from_yaml(dumped, "dump.yaml");
    expect_scenario_eq(back, s);
    EXPECT_EQ(scenario_to_yaml(back), dumped);
  }
}

TEST(ConfigScenario, OddValuesRoundTrip) {
  c::Scenario s;
  s.name = "true";  // a name that YAML could read as another type
  s.duration_s = 12.345678901234567;
  s.initial_position_m = c::Vec3(0.1, -0.2, 0.3);
  s.takeoff = {1.0 / 3.0, 2.5};
  s.forces = {{4.0, 0.001, c::Vec3(1e-7, -3.3, 0.0)}, {6.0, 1.0 / 7.0, c::Vec3(0, 0, 2)}};
  s.landing = c::LandingSpec{7.0, 5.0};
  expect_scenario_eq(scenario_from_yaml(scenario_to_yaml(s), "dump.yaml"), s);
  s.forces.clear();
  s.landing.reset();
  expect_scenario_eq(scenario_from_yaml(scenario_to_yaml(s), "dump.yaml"), s);
}

}  // namespace
