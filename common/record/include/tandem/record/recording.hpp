// A recording in rosbag2's SQLite (.db3) layout: tables `topics` (id, name, type,
// serialization_format, offered_qos_profiles) and `messages` (id, topic_id, timestamp = receive
// time in ns, data = the CDR sample), plus `metadata` (one JSON document, valid YAML like
// rosbag2's). `messages` has one more column, `source_timestamp` (the DDS source timestamp in ns),
// which rosbag2's readers ignore as they name their columns. docs/recording.md describes it.
//
// add_sample() may be called from any thread (the middleware's); a writer thread inserts the
// queued samples in one transaction at a time, so that a callback never waits for the disk.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "tandem/record/sample_batches.hpp"
#include "tandem/record/writer.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace tandem::record {

class RecordingWriter : public Writer {
 public:
  /// Creates `path` (an existing file is replaced); throws RecordingError naming the path.
  explicit RecordingWriter(const std::filesystem::path& path);
  ~RecordingWriter() override;
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  /// Registers a topic (the IDL goes into the metadata, not per topic); returns its id.
  int add_topic(const TopicInfo& topic) override;
  int add_topic(const std::string& name, const std::string& type, const std::string& qos_yaml) {
    return add_topic(TopicInfo{name, type, qos_yaml, {}});
  }
  void add_sample(int topic_id, std::int64_t receive_ns, std::int64_t source_ns, std::vector<std::uint8_t> data) override;

  /// Writes what is queued, the metadata (with `extra` merged in: a JSON object as text) and
  /// closes the file. Idempotent.
  void close(const std::string& extra_metadata_json) override;

  std::uint64_t samples() const override { return total_.load(); }
  std::int64_t last_receive_ns() const override { return last_receive_ns_.load(); }
  std::vector<TopicCount> counts() const override;

 private:
  void exec(const char* sql);
  void flush(const std::vector<PendingSample>& batch);

  std::filesystem::path path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  mutable std::mutex mutex_;
  std::vector<TopicCount> topics_;   // index = id - 1
  std::int64_t first_ns_ = 0, last_ns_ = 0;
  bool closed_ = false;
  std::string error_;                // the first failure of the writes
  std::atomic<std::uint64_t> total_{0};
  std::atomic<std::int64_t> last_receive_ns_{0};
  SampleBatches batches_{mutex_};   // last: its thread stops before the rest goes
};

}  // namespace tandem::record
