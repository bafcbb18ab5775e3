// Every scenario of scenarios/ flies in the DART world (docs/worlds.md): the whole chain in
// process (chain::simulate, the stages the services run) with plant.engine=dart. Each flight
// ends without a crash; a push ends where its impulse over the admittance's damping says; the
// paper mission lands at <= 0.5 m/s; hovering takes the built-in world's rotor speeds within
// 0.1 %.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"

using namespace tandem;

namespace {

const std::filesystem::path kRoot = TANDEM_SOURCE_DIR;

control::Params params_for(const std::string& engine) {
  return config::load_params(kRoot / "config" / "default.yaml", {"plant.engine=" + engine});
}

std::vector<std::filesystem::path> scenario_files() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(kRoot / "scenarios")) {
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

/// The mean of every rotor speed column over [from_s, to_s).
double mean_rotor_speed(const chain::FlightLog& log, double from_s, double to_s) {
  const auto& columns = log.columns();
  std::vector<std::size_t> rotors;
  std::size_t t = 0;
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == "t_s") t = i;
    if (columns[i].rfind("w_", 0) == 0 && columns[i].size() > 6 && columns[i].ends_with("_radps")) rotors.push_back(i);
  }
  EXPECT_FALSE(rotors.empty());
  double sum = 0.0;
  long long count = 0;
  for (const auto& row : log.rows()) {
    if (row[t] < from_s || row[t] >= to_s) continue;
    for (std::size_t r : rotors) sum += row[r];
    count += static_cast<long long>(rotors.size());
  }
  EXPECT_GT(count, 0);
  return sum / static_cast<double>(count);
}

}  // namespace

class EveryScenario : public ::testing::TestWithParam<std::filesystem::path> {};

TEST_P(EveryScenario, FliesInDart) {
  const control::Params params = params_for("dart");
  const control::Scenario scenario = config::load_scenario(GetParam());
  const auto log = chain::simulate(params, scenario);
  const auto& s = log.summary();
  EXPECT_FALSE(s.diverged);
  EXPECT_FALSE(s.crashed);
  EXPECT_LT(s.max_tilt_deg, 30.0);
  // Where the pushes sent it: every horizontal axis' final displacement is the gated impulse
  // over the virtual damping (a 4 N x 2 s push: within 1 cm).
  for (int axis = 0; axis < 2; ++axis) {
    const double expected = scenario.initial_position_m[axis] +
                            s.force_impulse_ns[axis] / params.control.admittance.virtual_damping_nspm(axis);
    EXPECT_NEAR(s.final_position_m[axis], expected, 0.01) << "axis " << axis;
  }
  if (!scenario.landing) {
    // Vertically too: the take-off's height plus the vertical impulse over the damping.
    const double expected = scenario.takeoff.altitude_m + s.force_impulse_ns[2] / params.control.admittance.virtual_damping_nspm(2);
    EXPECT_NEAR(s.final_position_m[2], expected, 0.01);
  }
  if (scenario.landing) {
    ASSERT_TRUE(s.touchdown_speed_mps.has_value()) << "never touched down";
    EXPECT_LE(*s.touchdown_speed_mps, 0.5);
  }
  std::printf("%s in DART: max tilt %.2f deg, max position error %.4f m, final [%.4f, %.4f, %.4f]%s\n",
              scenario.name.c_str(), s.max_tilt_deg, s.max_position_error_m, s.final_position_m[0], s.final_position_m[1],
              s.final_position_m[2],
              s.touchdown_speed_mps ? (", touchdown " + std::to_string(*s.touchdown_speed_mps) + " m/s").c_str() : "");
}

INSTANTIATE_TEST_SUITE_P(Scenarios, EveryScenario, ::testing::ValuesIn(scenario_files()),
                         [](const auto& info) {
                           std::string name = info.param.stem().string();
                           for (char& c : name) if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

TEST(DartHover, RotorSpeedsAreTheBuiltInWorldsWithinATenthOfAPercent) {
  const control::Scenario hover = config::load_scenario(kRoot / "scenarios" / "hover.yaml");
  const double builtin = mean_rotor_speed(chain::simulate(params_for("builtin"), hover), 10.0, 20.0);
  const double dart = mean_rotor_speed(chain::simulate(params_for("dart"), hover), 10.0, 20.0);
  std::printf("hover rotor speed: builtin %.4f rad/s, DART %.4f rad/s (%.4f %%)\n", builtin, dart,
              100.0 * (dart - builtin) / builtin);
  EXPECT_NEAR(dart, builtin, 1e-3 * builtin);
}
