// tandem-bench-world: the plant's compute time per control step in each world (docs/worlds.md):
// chain::PlantStage's state_message(), sensor_messages() and apply() - what the plant service
// and tandem-sim run once per step - with the built-in world (the paper model and the full rigid
// body) and with DART. Prints one JSON object; a benchmark, not a test.
//
//   tandem-bench-world [--params FILE] [--set KEY=VALUE ...] [--steps K] [--repeats R] (--help)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tandem/chain/stages.hpp"
#include "tandem/cli/parse.hpp"
#include "tandem/config/config.hpp"
#include "tandem/control/mixer.hpp"
#include "tandem/world/world.hpp"

namespace {

struct Variant {
  const char* name;
  std::vector<std::string> sets;
};

// Microseconds per step of each of `repeats` runs of `steps` steps, a fresh stage per run.
std::vector<double> time_runs(const tandem::control::Params& params, double start_height_m, double rotor_radps,
                              long steps, long repeats, double& checksum) {
  using namespace tandem;
  control::Scenario scenario;
  scenario.name = "bench";
  scenario.duration_s = static_cast<double>(steps) * params.control.dt_s();
  scenario.initial_position_m = control::Vec3(0.0, 0.0, start_height_m);
  const int n = params.plant.vehicle.uav_count();
  std::vector<msg::RotorCmd> commands(n);
  for (int i = 0; i < n; ++i) {
    commands[i].uav_id = static_cast<std::uint8_t>(i + 1);
    for (double& w : commands[i].rotor_speed_radps) w = rotor_radps;
  }
  std::vector<double> us_per_step;
  for (long r = 0; r < repeats; ++r) {
    chain::PlantStage plant(params, scenario);
    const auto start = std::chrono::steady_clock::now();
    for (long k = 0; k < steps; ++k) {
      const msg::PlantState state = plant.state_message();
      checksum += plant.sensor_messages(state)[0].force_n[2];
      for (auto& c : commands) c.header.step = plant.step();
      plant.apply(commands);
    }
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    us_per_step.push_back(us / static_cast<double>(steps));
    checksum += plant.rigid_state().position_m.z();
  }
  return us_per_step;
}

void print_stats(std::vector<double> runs) {
  std::sort(runs.begin(), runs.end());
  const std::size_t m = runs.size();
  const double median = m % 2 ? runs[m / 2] : 0.5 * (runs[m / 2 - 1] + runs[m / 2]);
  std::printf("{\"median\": %.3f, \"min\": %.3f, \"max\": %.3f}", median, runs.front(), runs.back());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tandem-bench-world: times one plant step (chain::PlantStage: state, sensor readings, rotor "
               "command) in each world: builtin with plant.dynamics_model paper and rigid_body, and dart. Two "
               "cases each: hovering at 20 m (hover rotor speeds) and resting on the ground (rotors at their "
               "minimum speed, the ground contact active). Prints JSON: the median, min and max of the runs' "
               "microseconds per step, and each world's description"};
  std::string params_path;
  std::vector<std::string> sets;
  long steps = 20000, repeats = 5;
  app.add_option("--params", params_path, "parameter YAML file (default: built-in defaults = config/default.yaml)");
  app.add_option("--set", sets, "override a parameter by its dotted path (before each world's own settings)")->take_all();
  app.add_option("--steps", steps, "steps per run")->check(CLI::Range(1L, 1000000000L))->capture_default_str();
  app.add_option("--repeats", repeats, "runs per world and case")->check(CLI::Range(1L, 1000000000L))->capture_default_str();
  if (const auto code = tandem::cli::parse(app, argc, argv)) return *code;
  const std::optional<std::filesystem::path> params_file =
      params_path.empty() ? std::nullopt : std::optional<std::filesystem::path>(params_path);
  const std::vector<Variant> variants{
      {"builtin_paper", {"plant.engine=builtin", "plant.dynamics_model=paper"}},
      {"builtin_rigid_body", {"plant.engine=builtin", "plant.dynamics_model=rigid_body"}},
      {"dart", {"plant.engine=dart"}},
  };
  double checksum = 0;
  std::printf("{\"steps\": %ld, \"repeats\": %ld, \"plant_step_us\": {", steps, repeats);
  for (std::size_t v = 0; v < variants.size(); ++v) {
    std::vector<std::string> all = sets;
    all.insert(all.end(), variants[v].sets.begin(), variants[v].sets.end());
    tandem::control::Params params;
    try {
      params = tandem::config::load_params(params_file, all);
    } catch (const std::exception& error) {
      std::fprintf(stderr, "%s: %s\n", argv[0], error.what());
      return 2;
    }
    const auto& vehicle = params.plant.vehicle;
    // Each quadrotor carries an equal share of the system's weight, no moment: the speed the
    // adaptive loop trims to in a steady hover (the plant's own rotor model).
    const tandem::control::Mixer mixer(vehicle.arm_length_m, vehicle.rotor);
    const double hover_radps =
        mixer.rotor_speeds(vehicle.total_mass_kg() * vehicle.gravity_mps2 / vehicle.uav_count(), tandem::control::Vec3::Zero())
            .speed_radps(0);
    const auto hovering = time_runs(params, 20.0, hover_radps, steps, repeats, checksum);
    const auto resting = time_runs(params, 0.0, vehicle.rotor.speed_min_radps, steps, repeats, checksum);
    std::printf("%s\"%s\": {\"world\": \"%s\", \"hovering\": ", v ? ", " : "", variants[v].name,
                tandem::world::describe(params).c_str());
    print_stats(hovering);
    std::printf(", \"resting\": ");
    print_stats(resting);
    std::printf("}");
  }
  std::printf("}, \"checksum\": %.6g}\n", std::isfinite(checksum) ? checksum : 0.0);
  return std::isfinite(checksum) ? 0 : 1;
}
