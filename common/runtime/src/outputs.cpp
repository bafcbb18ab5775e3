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
  if (std::fflush(file_) != 0) throw std::runtime_error("cannot write " + path.string());
  ring_.resize(kRingRows);
  for (auto& slot : ring_) slot.reserve(columns.size());
  writer_ = std::thread([this] { writer_loop(); });
}

TrajectoryStream::~TrajectoryStream() {
  try {
    close();
  } catch (...) {
  }
}

void TrajectoryStream::append(const std::vector<double>& row) {
  {
    std::unique_lock lock(mutex_);
    if (!file_ || closing_) throw std::runtime_error("cannot write " + path_.string() + ": already closed");
    if (!error_.empty()) throw std::runtime_error(error_);
    room_.wait(lock, [this] { return queued_ < ring_.size() || !error_.empty(); });
    if (!error_.empty()) throw std::runtime_error(error_);
    ring_[(head_ + queued_) % ring_.size()].assign(row.begin(), row.end());
    ++queued_;
  }
  wake_.notify_one();
  ++rows_;
}

void TrajectoryStream::writer_loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return queued_ > 0 || closing_; });
    if (queued_ == 0) return;   // closing, and everything written
    // The slot at head_ is the writer's until it is released: append() fills other slots.
    const std::vector<double>& row = ring_[head_];
    lock.unlock();
    write_line(file_, row);
    const bool ok = std::fflush(file_) == 0;
    lock.lock();
    if (!ok && error_.empty()) error_ = "cannot write " + path_.string();
    head_ = (head_ + 1) % ring_.size();
    --queued_;
    room_.notify_all();
  }
}

void TrajectoryStream::close() {
  {
    std::lock_guard lock(mutex_);
    if (!file_) return;
    closing_ = true;
  }
  wake_.notify_all();
  if (writer_.joinable()) writer_.join();
  std::FILE* f = file_;
  file_ = nullptr;
  const bool closed = std::fclose(f) == 0;
  if (!error_.empty()) throw std::runtime_error(error_);
  if (!closed) throw std::runtime_error("cannot write " + path_.string());
}

nlohmann::json failsafe_event_json(const std::string& service, long long step, double dt_s, const std::string& input,
                                   const std::string& from, const std::string& to, const std::string& reason) {
  return {{"t_s", static_cast<double>(step) * dt_s}, {"step", step}, {"service", service}, {"input", input},
          {"from", from}, {"to", to}, {"reason", reason}};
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
