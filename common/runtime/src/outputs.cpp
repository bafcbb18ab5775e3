#include "tandem/runtime/outputs.hpp"

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace tandem::runtime {

void write_trajectory_csv(const std::filesystem::path& path, const chain::FlightLog& log) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path.string());
  const auto& cols = log.columns();
  for (size_t i = 0; i < cols.size(); ++i) std::fprintf(f, "%s%s", i ? "," : "", cols[i].c_str());
  std::fputc('\n', f);
  for (const auto& row : log.rows()) {
    for (size_t i = 0; i < row.size(); ++i) std::fprintf(f, "%s%.17g", i ? "," : "", row[i]);
    std::fputc('\n', f);
  }
  if (std::fclose(f) != 0) throw std::runtime_error("cannot write " + path.string());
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
