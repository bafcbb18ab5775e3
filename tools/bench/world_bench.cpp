// tandem-bench-world: the plant's compute time per control step in each world (docs/worlds.md):
// chain::PlantStage's state_message(), sensor_messages() and apply() - what the plant service
// and tandem-sim run once per step - with the built-in world (the paper model and the full rigid
// body) and with DART. Prints one JSON object; a benchmark, not a test.
//
//   tandem-bench-world [--params FILE] [--set KEY=VALUE ...] [--steps K] [--repeats R]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "tandem/chain/stages.hpp"
#include "tandem/config/config.hpp"
#include "tandem/control/mixer.hpp"
#include "tandem/world/world.hpp"

namespace {

[[noreturn]] void usage(const char* prog, const std::string& error) {
  std::FILE* out = error.empty() ? stdout : stderr;
  if (!error.empty()) std::fprintf(out, "%s: %s\n", prog, error.c_str());
  std::fprintf(out,
               "usage: %s [--params FILE] [--set KEY=VALUE ...] [--steps K] [--repeats R]\n"
               "  Times one plant step (chain::PlantStage: state, sensor readings, rotor command)\n"
               "  in each world: builtin with plant.dynamics_model paper and rigid_body, and dart.\n"
               "  Two cases each: hovering at 20 m (hover rotor speeds) and resting on the ground\n"
               "  (rotors at their minimum speed, the ground contact active). K steps per run\n"
               "  (default 20000), R runs (default 5); prints JSON: the median, min and max of the\n"
               "  runs' microseconds per step, and each world's description.\n",
               prog);
  std::exit(error.empty() ? 0 : 2);
}

long parse_count(const char* prog, const std::string& option, const std::string& value) {
  char* end = nullptr;
  const long n = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || n < 1) usage(prog, option + " '" + value + "': expected an integer >= 1");
  return n;
}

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
  std::optional<std::filesystem::path> params_file;
  std::vector<std::string> sets;
  long steps = 20000, repeats = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") usage(argv[0], "");
    if (i + 1 >= argc) usage(argv[0], arg + " needs a value (or is unknown)");
    const std::string value = argv[++i];
    if (arg == "--params") params_file = value;
    else if (arg == "--set") sets.push_back(value);
    else if (arg == "--steps") steps = parse_count(argv[0], arg, value);
    else if (arg == "--repeats") repeats = parse_count(argv[0], arg, value);
    else usage(argv[0], "unknown option '" + arg + "'");
  }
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
