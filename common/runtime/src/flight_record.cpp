#include "tandem/runtime/flight_record.hpp"

#include <algorithm>
#include <iterator>

#include "tandem/runtime/options.hpp"
#include "tandem/runtime/timing.hpp"
#include "tandem/world/world.hpp"

namespace tandem::runtime {

FlightRecord::FlightRecord(const control::Params& params, const control::Scenario& scenario, Mode mode)
    : params_(params), scenario_name_(scenario.name), mode_(mode), log_(params, scenario) {}

void FlightRecord::open(const std::filesystem::path& out_dir) {
  out_dir_ = out_dir;
  std::filesystem::create_directories(out_dir_);
  trajectory_ = std::make_unique<TrajectoryStream>(out_dir_ / "trajectory.csv", log_.columns());
}

void FlightRecord::record(const chain::StepRecord& record) {
  log_.record(record);
  if (trajectory_ && log_.rows().size() > trajectory_->rows()) trajectory_->append(log_.rows().back());
}

void FlightRecord::record_hops(const msg::PlantState& s, const msg::Reference& r, const msg::AttitudeSetpoint& sp,
                               const msg::WrenchCmd& w, const std::vector<msg::RotorCmd>& cmds) {
  int64_t last_cmd = 0;
  for (const auto& c : cmds) last_cmd = std::max(last_cmd, c.header.stamp_ns);
  const int64_t now = wall_clock_ns();
  const int64_t marks[] = {s.header.stamp_ns, r.header.stamp_ns, sp.header.stamp_ns, w.header.stamp_ns, last_cmd, now};
  for (std::size_t h = 0; h + 1 < std::size(marks); ++h) hop_ns_[h].push_back(marks[h + 1] - marks[h]);
}

void FlightRecord::add_event(const msg::FailsafeStatus& status) {
  std::lock_guard lock(events_mutex_);
  events_.push_back(status);
}

nlohmann::json FlightRecord::write(nlohmann::json end, double wall_s, nlohmann::json timing, const nlohmann::json& extra) {
  const long long steps = log_.summary().steps;
  end["trajectory_rows"] = log_.rows().size();   // one every log_every_steps steps, from step 0
  end["log_every_steps"] = log_.log_every_steps();
  nlohmann::json summary = summary_to_json(log_.summary());
  summary["scenario"] = scenario_name_;
  summary["mode"] = to_string(mode_);
  summary["world"] = world::describe(params_);
  summary["sim_wall_s"] = wall_s;
  summary["end"] = end;
  timing["steps"] = steps;
  timing["wall_s"] = wall_s;
  timing["steps_per_s"] = wall_s > 0 ? double(steps) / wall_s : 0.0;
  if (mode_ == Mode::lockstep) {
    // The step-indexed segments of record_hops() in chain order (index), and the DDS hops in
    // each (the bench reads both from here): plant -> force bridge -> admittance, admittance ->
    // position controller, -> attitude controller, -> allocator -> agents, agents -> plant.
    static const std::pair<const char*, int> segments[] = {{"state_to_reference", 2}, {"reference_to_setpoint", 1},
                                                           {"setpoint_to_wrench_cmd", 1}, {"wrench_cmd_to_rotor_cmd", 2},
                                                           {"rotor_cmd_to_plant", 1}};
    static_assert(std::size(segments) == std::tuple_size_v<decltype(hop_ns_)>);
    int chain_hops = 0;
    for (std::size_t h = 0; h < hop_ns_.size(); ++h) {
      const auto hop = summarize_latencies(hop_ns_[h]);
      timing["hops_us"][segments[h].first] = {{"p50", hop.p50_us}, {"p99", hop.p99_us}, {"mean", hop.mean_us},
                                              {"hops", segments[h].second}, {"index", h}};
      chain_hops += segments[h].second;
    }
    timing["chain_hops"] = chain_hops;
  }
  summary["timing"] = timing;
  {
    std::lock_guard lock(events_mutex_);
    nlohmann::json events = nlohmann::json::array();
    auto sorted = events_;
    std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.header.step < b.header.step; });
    for (const auto& e : sorted) {
      events.push_back(failsafe_event_json(e.service, e.header.step, params_.control.dt_s(), e.input, e.from_mode,
                                           e.to_mode, e.reason));
    }
    summary["failsafe_events"] = events;
  }
  for (const auto& [key, value] : extra.items()) summary[key] = value;
  if (trajectory_) trajectory_->close();
  write_json(out_dir_ / "summary.json", summary);
  return summary;
}

}  // namespace tandem::runtime
