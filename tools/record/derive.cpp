// tandem-record-derive: the flight record of a recording -- trajectory.csv and the flight
// figures of summary.json -- by the plant's own code: the recorded samples, decoded, become the
// plant's StepRecords (chain::FlightReplay) for chain::FlightLog, with the parameters and the
// scenario the run flew (the recording's metadata). docs/recording.md, "The flight record".
#include "tandem/cli/parse.hpp"

#include <cstdio>
#include <filesystem>

#include "tandem/chain/flight_replay.hpp"
#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"
#include "tandem/record/cdr.hpp"
#include "tandem/record/reader.hpp"
#include "tandem/runtime/outputs.hpp"

using namespace tandem;

namespace {

std::string metadata_text(const nlohmann::json& meta, const char* key, const std::string& file) {
  if (!meta.contains(key) || !meta[key].is_string()) {
    throw record::RecordingError("recording '" + file + "': its metadata has no '" + key +
                                 "' (recorded by an older recorder, or not closed): cannot rebuild the flight record");
  }
  return meta[key].get<std::string>();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tandem-record-derive: trajectory.csv and summary.json of a recording (.mcap or .db3), by the "
               "plant's own flight record code, with the parameters and scenario the run flew"};
  std::string input, out_dir;
  app.add_option("recording", input, "the recording (tandem run --record)")->required();
  app.add_option("--out", out_dir, "directory for trajectory.csv and summary.json")->required();
  if (const auto code = tandem::cli::parse(app, argc, argv)) return *code;
  try {
    auto reader = record::open_reader(input);
    const nlohmann::json& meta = reader->metadata();
    const control::Params params =
        config::params_from_yaml(metadata_text(meta, "effective_parameters", input), input + " (metadata effective_parameters)");
    const control::Scenario scenario =
        config::scenario_from_yaml(metadata_text(meta, "scenario", input), input + " (metadata scenario)");
    chain::FlightLog log(params, scenario);
    chain::FlightReplay replay(params.plant.vehicle.uav_count(), log);
    long long undecodable = 0;
    std::string first_error;
    const auto feed = [&](const record::RecordedMessage& m, auto sample) {
      using T = decltype(sample);
      std::string error;
      if (auto decoded = record::decode_cdr<T>(m.data, &error)) {
        replay.add(*decoded);
      } else if (undecodable++ == 0) {
        first_error = m.topic + ": " + error;
      }
    };
    reader->for_each([&](const record::RecordedMessage& m) {
      if (m.topic == "tandem/state") feed(m, msg::PlantState{});
      else if (m.topic == "tandem/reference") feed(m, msg::Reference{});
      else if (m.topic == "tandem/setpoint") feed(m, msg::AttitudeSetpoint{});
      else if (m.topic == "tandem/wrench_cmd") feed(m, msg::WrenchCmd{});
      else if (m.topic == "tandem/rotor_cmd") feed(m, msg::RotorCmd{});
    });
    replay.finish();
    if (replay.counts().steps == 0) {
      throw record::RecordingError("recording '" + input + "': no tandem/state sample: nothing to rebuild");
    }
    const std::filesystem::path out(out_dir);
    std::filesystem::create_directories(out);
    runtime::write_trajectory_csv(out / "trajectory.csv", log);
    nlohmann::json summary = runtime::summary_to_json(log.summary());
    summary["scenario"] = scenario.name;
    summary["mode"] = meta.value("mode", "");
    const auto& c = replay.counts();
    summary["derived_from"] = {{"recording", std::filesystem::absolute(input).string()},
                               {"steps_planned", chain::scenario_steps(params, scenario)},
                               {"steps_without_state", c.steps_without_state},
                               {"inputs_filled", c.inputs_filled},
                               {"late_samples", c.late_samples},
                               {"undecodable_samples", undecodable},
                               {"first_undecodable", first_error}};
    runtime::write_json(out / "summary.json", summary);
    std::printf("%s: %lld steps (%lld without a recorded state, %lld inputs from an earlier step, %lld undecodable samples)\n",
                (out / "trajectory.csv").c_str(), c.steps, c.steps_without_state, c.inputs_filled, undecodable);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tandem-record-derive: %s\n", e.what());
    return 1;
  }
}
