// tandem-sim: the whole control chain and the plant in one process.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <unistd.h>

#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"
#include "tandem/runtime/outputs.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tandem-sim: fly a scenario with the whole Tandem chain in one process"};
  std::string scenario_file, out_dir, params_file;
  std::vector<std::string> sets;
  bool quiet = false;
  app.add_option("--scenario", scenario_file, "scenario YAML file")->required();
  app.add_option("--out", out_dir, "output directory (trajectory.csv, summary.json)")->required();
  app.add_option("--params", params_file, "parameter YAML file (default: built-in defaults = config/default.yaml)");
  app.add_option("--set", sets, "override a parameter by its dotted path, e.g. plant.payload_mass_kg=0.9")
      ->take_all();
  app.add_flag("--quiet", quiet, "no progress output");
  CLI11_PARSE(app, argc, argv);

  tandem::control::Params params;
  tandem::control::Scenario scenario;
  try {
    params = tandem::config::load_params(params_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(params_file), sets);
    scenario = tandem::config::load_scenario(scenario_file);
  } catch (const tandem::config::ConfigError& e) {
    std::cerr << "tandem-sim: " << e.what() << '\n';
    return 2;
  }

  try {
    std::filesystem::create_directories(out_dir);
    const bool show_progress = !quiet && isatty(STDERR_FILENO);
    const auto start = std::chrono::steady_clock::now();
    const auto progress = [&](long long k, long long total) {
      if (!show_progress) return;
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "\r  sim %7.2f / %.2f s   %8.0f steps/s ", k * params.control.dt_s(),
                   total * params.control.dt_s(), wall > 0 ? k / wall : 0.0);
    };
    const tandem::chain::FlightLog log = tandem::chain::simulate(params, scenario, progress);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (show_progress) std::fprintf(stderr, "\r%60s\r", "");

    const std::filesystem::path out(out_dir);
    tandem::runtime::write_trajectory_csv(out / "trajectory.csv", log);
    nlohmann::json summary = tandem::runtime::summary_to_json(log.summary());
    summary["scenario"] = scenario.name;
    summary["sim_wall_s"] = wall_s;
    summary["sim_speed_x_realtime"] = wall_s > 0 ? scenario.duration_s / wall_s : 0.0;
    summary["mode"] = "in-process";
    tandem::runtime::write_json(out / "summary.json", summary);
    std::ofstream(out / "params_used.yaml") << tandem::config::params_to_yaml(params);
    if (!quiet) {
      const auto& s = log.summary();
      std::printf("tandem-sim: %s: %.1f s simulated in %.3f s (%.0fx real time); final position [%.4f, %.4f, %.4f] m, "
                  "max error %.4f m%s\n",
                  scenario.name.c_str(), scenario.duration_s, wall_s, scenario.duration_s / wall_s,
                  s.final_position_m[0], s.final_position_m[1], s.final_position_m[2], s.max_position_error_m,
                  s.diverged ? ", DIVERGED" : "");
    }
    return log.summary().diverged ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "tandem-sim: " << e.what() << '\n';
    return 1;
  }
}
