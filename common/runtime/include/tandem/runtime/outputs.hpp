// Writing a flight's outputs: trajectory.csv and summary.json.
#pragma once

#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>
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
///
/// The formatting and the write are a thread of its own: append() copies the row into a ring
/// (no allocation once the ring's rows exist) and wakes it, so that a write the kernel holds
/// back (dirty-page throttling under another process's I/O) never stalls the caller's control
/// loop. A full ring (kRingRows rows unwritten) makes append() wait rather than drop a row.
/// A failed write is thrown by the next append() or by close().
class TrajectoryStream {
 public:
  static constexpr std::size_t kRingRows = 4096;
  TrajectoryStream(const std::filesystem::path& path, const std::vector<std::string>& columns);
  ~TrajectoryStream();
  TrajectoryStream(const TrajectoryStream&) = delete;
  TrajectoryStream& operator=(const TrajectoryStream&) = delete;
  void append(const std::vector<double>& row);
  /// Writes the rows still queued and closes the file; throws if the data could not be written.
  void close();
  /// Rows appended so far.
  std::size_t rows() const { return rows_; }

 private:
  void writer_loop();
  std::filesystem::path path_;
  std::FILE* file_;
  std::size_t rows_ = 0;
  std::mutex mutex_;
  std::condition_variable wake_, room_;
  std::vector<std::vector<double>> ring_;
  std::size_t head_ = 0, queued_ = 0;   // the oldest unwritten row, and how many there are
  bool closing_ = false;
  std::string error_;
  std::thread writer_;
};

nlohmann::json summary_to_json(const chain::FlightSummary& summary);

/// One entry of summary.json `failsafe_events`, the same for the plant of a distributed run and
/// for tandem-sim: {t_s, step, service, input, from, to, reason}; t_s is the step's sim time.
nlohmann::json failsafe_event_json(const std::string& service, long long step, double dt_s, const std::string& input,
                                   const std::string& from, const std::string& to, const std::string& reason);

/// Pretty-printed JSON, written atomically (temporary file + rename).
void write_json(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace tandem::runtime
