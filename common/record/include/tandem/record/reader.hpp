// Reading a recording back (docs/recording.md): an MCAP file (.mcap: the records of the MCAP
// specification, chunks uncompressed or zstd) or rosbag2's SQLite layout (.db3). The run's
// metadata (the `tandem` object the recorder wrote at close), then every message in the order
// it was received.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include "tandem/record/writer.hpp"

namespace tandem::record {

struct RecordedMessage {
  const std::string& topic;
  const std::string& type;                  // the schema's name, e.g. tandem::PlantState
  std::int64_t receive_ns;                  // MCAP log time, rosbag2 timestamp
  std::int64_t source_ns;                   // MCAP publish time, the source_timestamp column
  std::span<const std::uint8_t> data;       // CDR with its encapsulation header
};

class Reader {
 public:
  virtual ~Reader() = default;
  /// The recorder's `tandem` metadata object (empty if the recording has none: not closed).
  virtual const nlohmann::json& metadata() const = 0;
  /// Calls `on_message` for every message, in the file's order (receive order).
  virtual void for_each(const std::function<void(const RecordedMessage&)>& on_message) = 0;
};

/// The reader for `path` by its extension; RecordingError naming the file and what is wrong
/// with it (not there, not MCAP, truncated, an unsupported compression...).
std::unique_ptr<Reader> open_reader(const std::filesystem::path& path);

}  // namespace tandem::record
