// Writing a flight's outputs: trajectory.csv and summary.json.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "tandem/chain/flight_log.hpp"

namespace tandem::runtime {

/// Every value with 17 significant digits, so that the file holds the exact doubles (two
/// identical runs give byte-identical files; comparisons to 1e-9 are meaningful).
void write_trajectory_csv(const std::filesystem::path& path, const chain::FlightLog& log);

nlohmann::json summary_to_json(const chain::FlightSummary& summary);

/// Pretty-printed JSON, written atomically (temporary file + rename).
void write_json(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace tandem::runtime
