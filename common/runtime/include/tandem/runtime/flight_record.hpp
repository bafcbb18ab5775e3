// The flight record of a plant: trajectory.csv as the flight goes and summary.json at its end
// (docs/runner.md, "Results"), whatever world flies and whichever clock steps it. Written
// however the flight ends: a plant killed mid-flight leaves every row logged before, and one
// that fails writes the summary with every step flown and why it ended.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include "tandem/chain/flight_log.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/scenario.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/runtime/outputs.hpp"
#include "tandem/runtime/topics.hpp"

namespace tandem::runtime {

class FlightRecord {
 public:
  FlightRecord(const control::Params& params, const control::Scenario& scenario, Mode mode);

  /// Starts trajectory.csv in `out_dir` (created if missing).
  void open(const std::filesystem::path& out_dir);
  /// The flight record of one step: the log, and its row in trajectory.csv at once.
  void record(const chain::StepRecord& record);
  /// Lockstep: where the step's time went, from the source stamps along the chain.
  void record_hops(const msg::PlantState& s, const msg::Reference& r, const msg::AttitudeSetpoint& sp,
                   const msg::WrenchCmd& w, const std::vector<msg::RotorCmd>& cmds);
  /// A failsafe transition of any service (tandem/status; any thread).
  void add_event(const msg::FailsafeStatus& status);

  const chain::FlightLog& log() const { return log_; }
  const std::vector<std::string>& columns() const { return log_.columns(); }

  /// Closes trajectory.csv and writes summary.json: the log's figures, the scenario, the mode,
  /// the world, `end`, `timing` (given the steps, the wall time and the rate; lockstep: the
  /// chain's segments), the failsafe events, and the keys of `extra`. Returns the summary.
  nlohmann::json write(nlohmann::json end, double wall_s, nlohmann::json timing, const nlohmann::json& extra);

 private:
  control::Params params_;
  std::string scenario_name_;
  Mode mode_;
  chain::FlightLog log_;
  std::filesystem::path out_dir_;
  std::unique_ptr<TrajectoryStream> trajectory_;
  std::array<std::vector<int64_t>, 5> hop_ns_;
  std::mutex events_mutex_;
  std::vector<msg::FailsafeStatus> events_;
};

}  // namespace tandem::runtime
