#include "tandem/runtime/outputs.hpp"

#include <cstdio>
#include <iterator>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

namespace tandem::runtime {

namespace {
void write_line(std::FILE* f, const std::vector<std::string>& columns) {
  for (size_t i = 0; i < columns.size(); ++i) std::fprintf(f, "%s%s", i ? "," : "", columns[i].c_str());
  std::fputc('\n', f);
}
// %.17g: the exact double, the same text for the same value (tools/tandem_cli/record.py writes
// the same). fmt's "{:.17g}" gives printf's text byte for byte (12 million doubles compared,
// NaN and infinities included) in half its time, and the trajectory is most of what tandem-sim
// spends outside the flight itself.
void write_line(std::FILE* f, const std::vector<double>& row) {
  fmt::memory_buffer line;
  for (size_t i = 0; i < row.size(); ++i) fmt::format_to(std::back_inserter(line), "{}{:.17g}", i ? "," : "", row[i]);
  line.push_back('\n');
  std::fwrite(line.data(), 1, line.size(), f);
}
}  // namespace

void write_trajectory_csv(const std::filesystem::path& path, const chain::FlightLog& log) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path.string());
  write_line(f, log.columns());
  for (const auto& row : log.rows()) write_line(f, row);
  if (std::fclose(f) != 0) throw std::runtime_error("cannot write " + path.string());
}

TrajectoryStream::TrajectoryStream(const std::filesystem::path& path, const std::vector<std::string>& columns)
    : path_(path), file_(std::fopen(path.c_str(), "w")) {
  if (!file_) throw std::runtime_error("cannot write " + path.string());
  write_line(file_, columns);
  flush();
}

TrajectoryStream::~TrajectoryStream() {
  if (file_) std::fclose(file_);
}

void TrajectoryStream::append(const std::vector<double>& row) {
  if (!file_) throw std::runtime_error("cannot write " + path_.string() + ": already closed");
  write_line(file_, row);
  flush();
  ++rows_;
}

void TrajectoryStream::flush() {
  if (std::fflush(file_) != 0) throw std::runtime_error("cannot write " + path_.string());
}

void TrajectoryStream::close() {
  if (!file_) return;
  std::FILE* f = file_;
  file_ = nullptr;
  if (std::fclose(f) != 0) throw std::runtime_error("cannot write " + path_.string());
}

nlohmann::json summary_to_json(const chain::FlightSummary& s) {
  nlohmann::json j;
  j["final_position_m"] = s.final_position_m;
  j["max_position_error_m"] = s.max_position_error_m;
  j["rms_position_error_m"] = s.rms_position_error_m;
  j["max_tilt_deg"] = s.max_tilt_deg;
  j["peak_thrust_n"] = s.peak_thrust_n;
  j["rotor_speed_min_radps"] = s.rotor_speed_min_radps;
  j["rotor_speed_max_radps"] = s.rotor_speed_max_radps;
  j["rotor_saturation_fraction"] = s.rotor_saturation_fraction;
  j["kv_final"] = s.kv_final;
  j["force_impulse_ns"] = s.force_impulse_ns;
  j["diverged"] = s.diverged;
  j["min_altitude_m"] = s.min_altitude_m;
  j["max_descent_speed_mps"] = s.max_descent_speed_mps;
  j["touchdown_speed_mps"] = s.touchdown_speed_mps ? nlohmann::json(*s.touchdown_speed_mps) : nlohmann::json(nullptr);
  j["crashed"] = s.crashed;
  j["steps"] = s.steps;
  return j;
}

void write_json(const std::filesystem::path& path, const nlohmann::json& value) {
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write " + tmp);
    out << value.dump(2) << '\n';
    if (!out) throw std::runtime_error("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace tandem::runtime
