// What the recorder writes into: one interface, two formats, chosen by the file's extension
// (docs/recording.md): `.mcap` an MCAP file (McapWriter, the default of `tandem run --record`),
// `.db3` rosbag2's SQLite layout (RecordingWriter).
//
// add_sample() may be called from any thread (the middleware's); each writer queues the samples
// and a thread of its own writes them, so that a callback never waits for the disk.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace tandem::record {

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A recorded topic: its DDS name and type, the QoS the recorder's reader used (rosbag2's
/// offered_qos_profiles YAML) and the IDL that defines the type (every IDL file, includes
/// resolved: MCAP's `omgidl` schema).
struct TopicInfo {
  std::string name;
  std::string type;   // e.g. tandem::PlantState
  std::string qos_yaml;
  std::string idl;    // the schema's text
  // A DDS topic is CDR with the IDL; a channel the recorder derives (the 3D scene) is JSON with
  // a JSON Schema (MCAP's well-known encodings).
  std::string message_encoding = "cdr";
  std::string schema_encoding = "omgidl";
};

struct TopicCount {
  std::string name;
  std::string type;
  std::uint64_t count = 0;
};

class Writer {
 public:
  virtual ~Writer() = default;
  /// Registers a topic; returns its id (call before samples flow).
  virtual int add_topic(const TopicInfo& topic) = 0;
  /// One sample as it came off the wire (CDR with its encapsulation header), with the time it
  /// was received and its DDS source timestamp (ns since the epoch).
  virtual void add_sample(int topic_id, std::int64_t receive_ns, std::int64_t source_ns, std::vector<std::uint8_t> data) = 0;
  /// Writes what is queued and the metadata (a JSON object as text), and closes the file.
  /// Idempotent; throws RecordingError naming the file if a write failed.
  virtual void close(const std::string& metadata_json) = 0;
  virtual std::uint64_t samples() const = 0;
  /// Wall-clock ns of the newest sample (0: none yet).
  virtual std::int64_t last_receive_ns() const = 0;
  virtual std::vector<TopicCount> counts() const = 0;
};

/// The writer for `path` by its extension: `.mcap` or `.db3`; anything else is a
/// RecordingError naming the path and the extensions expected. An existing file is replaced.
std::unique_ptr<Writer> open_writer(const std::filesystem::path& path);

}  // namespace tandem::record
