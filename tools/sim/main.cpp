// tandem-sim: the whole control chain and the plant in one process.
#include "tandem/cli/parse.hpp"
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <unistd.h>

#include "faults.hpp"
#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"
#include "tandem/world/world.hpp"
#include "tandem/runtime/outputs.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tandem-sim: fly a scenario with the whole Tandem chain in one process"};
  std::string scenario_file, out_dir, params_file;
  std::vector<std::string> sets;
  bool quiet = false;
  std::string mode = "lockstep";
  std::vector<std::string> fault_specs;
  double restart_gap_s = 0.5;
  std::uint64_t fault_seed = 0;
  app.add_option("--scenario", scenario_file, "scenario YAML file")->required();
  app.add_option("--out", out_dir, "output directory (trajectory.csv, summary.json)")->required();
  app.add_option("--params", params_file, "parameter YAML file (default: built-in defaults = config/default.yaml)");
  app.add_option("--set", sets, "override a parameter by its dotted path, e.g. plant.payload_mass_kg=0.9")
      ->take_all();
  app.add_flag("--quiet", quiet, "no progress output");
  app.add_option("--mode", mode, "lockstep (default) or realtime: which failsafe thresholds and input semantics the "
                                 "consumers use (docs/failsafe.md, \"In process\")")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  app.add_option("--fault", fault_specs, "inject a fault in process (repeatable), the grammar of docs/fault-injection.md: "
                                         "kill:SERVICE@T, stop:SERVICE@T+D, restart:SERVICE@T, delay:TOPIC@T=MS, "
                                         "drop:TOPIC@T+D=P, corrupt:TOPIC@T+D");
  app.add_option("--restart-gap-s", restart_gap_s, "sim time a restarted service is down (default 0.5)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--fault-seed", fault_seed, "seed of the drop decisions (as TANDEM_FAULTS_SEED)");
  if (const auto code = tandem::cli::parse(app, argc, argv)) return *code;

  tandem::control::Params params;
  tandem::config::Deployment deployment;   // the lockstep wait, for the delay model
  tandem::control::Scenario scenario;
  try {
    auto settings = tandem::config::load_settings(
        params_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(params_file), sets);
    params = std::move(settings.params);
    deployment = settings.deployment;
    scenario = tandem::config::load_scenario(scenario_file);
  } catch (const tandem::config::ConfigError& e) {
    std::cerr << "tandem-sim: " << e.what() << '\n';
    return 2;
  }
  tandem::sim::InProcessFaults faults;
  try {
    faults = tandem::sim::build_faults(fault_specs, params, restart_gap_s, fault_seed);
  } catch (const tandem::bus::FaultSpecError& e) {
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
    tandem::chain::SimulationOptions options;
    options.realtime = mode == "realtime";
    options.lockstep_input_timeout_ms = deployment.lockstep_input_timeout_ms;
    options.faults = &faults.schedule;
    options.progress = progress;
    const tandem::chain::SimulationRun run = tandem::chain::simulate(params, scenario, options);
    const tandem::chain::FlightLog& log = run.log;
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (show_progress) std::fprintf(stderr, "\r%60s\r", "");

    const std::filesystem::path out(out_dir);
    tandem::runtime::write_trajectory_csv(out / "trajectory.csv", log);
    nlohmann::json summary = tandem::runtime::summary_to_json(log.summary());
    summary["scenario"] = scenario.name;
    summary["sim_wall_s"] = wall_s;
    summary["sim_speed_x_realtime"] = wall_s > 0 ? scenario.duration_s / wall_s : 0.0;
    summary["mode"] = "in-process";
    summary["world"] = tandem::world::describe(params);
    summary["timing"] = mode;
    summary["failsafe_events"] = nlohmann::json::array();
    const double dt = params.control.dt_s();
    for (const auto& e : run.events) {
      summary["failsafe_events"].push_back(tandem::runtime::failsafe_event_json(
          e.service, e.transition.step, dt, e.transition.input, std::string(tandem::msg::to_string(e.transition.from)),
          std::string(tandem::msg::to_string(e.transition.to)), e.transition.reason));
    }
    summary["samples_rejected"] = run.rejected;
    summary["faults"] = tandem::sim::fault_records(faults, run, dt);
    summary["end"] = {{"reason", log.summary().diverged ? "diverged" : "completed"},
                      {"exit_code", log.summary().diverged ? 1 : 0},
                      {"steps_flown", log.summary().steps}};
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
