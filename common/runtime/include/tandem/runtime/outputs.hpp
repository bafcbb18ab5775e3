// Writing a flight's outputs: trajectory.csv and summary.json.
#pragma once

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tandem/chain/flight_log.hpp"

namespace tandem::runtime {

/// Every value with 17 significant digits, so that the file holds the exact doubles (two
/// identical runs give byte-identical files; comparisons to 1e-9 are meaningful).
void write_trajectory_csv(const std::filesystem::path& path, const chain::FlightLog& log);

/// trajectory.csv written as the flight goes: the header at once, each row as it is logged,
/// flushed to the kernel at once, so that a process killed mid-flight leaves every row it had
/// logged. The same bytes as write_trajectory_csv of the same log.
class TrajectoryStream {
 public:
  TrajectoryStream(const std::filesystem::path& path, const std::vector<std::string>& columns);
  ~TrajectoryStream();
  TrajectoryStream(const TrajectoryStream&) = delete;
  TrajectoryStream& operator=(const TrajectoryStream&) = delete;
  void append(const std::vector<double>& row);
  /// Closes the file; throws if the data could not be written.
  void close();
  std::size_t rows() const { return rows_; }

 private:
  void flush();
  std::filesystem::path path_;
  std::FILE* file_;
  std::size_t rows_ = 0;
};

nlohmann::json summary_to_json(const chain::FlightSummary& summary);

/// Pretty-printed JSON, written atomically (temporary file + rename).
void write_json(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace tandem::runtime
