// A recording in MCAP (https://mcap.dev/spec, version 0x30 "0"), written to the specification:
// the magic, a Header (profile "", library "tandem"), one Schema per message type (encoding
// `omgidl`, the project's IDL text, name e.g. `tandem::PlantState`) and one Channel per topic
// (message encoding `cdr`, metadata `offered_qos_profiles`), then the samples in zstd-compressed
// Chunks, each followed by its Message Index records; a Metadata record `tandem` (the run: scenario,
// parameters, vendors, commit, and what the readers need), Data End, and a summary section
// (Schemas, Channels, Statistics, Chunk Indexes, Metadata Index, Summary Offsets) with its CRC in
// the Footer. docs/recording.md describes what Tandem puts where.
//
// Samples are queued by add_sample() (any thread) and written by the writer's own thread; a
// chunk closes at 4 MiB of records or 1 s of samples, so that a killed recorder loses at most that.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "tandem/record/sample_batches.hpp"
#include "tandem/record/writer.hpp"

namespace tandem::record {

/// Every IDL file of the project as one text without #include lines (common.idl first, where
/// the others' includes point): what an `omgidl` schema carries, for any of the types.
const std::string& omgidl_schema_text();

class McapWriter : public Writer {
 public:
  /// Creates `path` (replaced if it exists; missing directories are created); throws
  /// RecordingError naming the path.
  explicit McapWriter(const std::filesystem::path& path);
  ~McapWriter() override;
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  int add_topic(const TopicInfo& topic) override;
  void add_sample(int topic_id, std::int64_t receive_ns, std::int64_t source_ns, std::vector<std::uint8_t> data) override;
  /// `metadata_json`: a JSON object; each member becomes one entry of the Metadata record
  /// `tandem` (strings as they are, anything else as JSON text).
  void close(const std::string& metadata_json) override;
  std::uint64_t samples() const override { return total_.load(); }
  std::int64_t last_receive_ns() const override { return last_receive_ns_.load(); }
  std::vector<TopicCount> counts() const override;

 private:
  struct Channel {
    TopicInfo topic;
    std::uint16_t schema_id;
    std::uint32_t sequence = 0;
    std::uint64_t count = 0;   // counted at add_sample (what counts() reports)
    std::uint64_t written = 0;   // written into chunks (the Statistics record)
  };
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length, index_length, compressed, uncompressed;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };

  void append(const std::vector<PendingSample>& batch);   // into the open chunk; may flush it
  void flush_chunk();
  void write(const std::vector<std::uint8_t>& bytes);
  std::vector<std::uint8_t> schema_record(std::uint16_t id) const;
  std::vector<std::uint8_t> channel_record(std::uint16_t id) const;

  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  std::uint64_t offset_ = 0;   // bytes written so far
  mutable std::mutex mutex_;   // the queue and the channels
  std::mutex file_mutex_;      // the file and offset_ (taken after mutex_ where both are)
  std::vector<Channel> channels_;                        // index = channel id - 1
  std::map<std::string, std::uint16_t> schema_ids_;      // by type name
  std::vector<std::string> schema_types_;                // index = schema id - 1
  std::vector<std::string> schema_idl_;
  std::vector<std::string> schema_encodings_;
  bool closed_ = false;
  std::string error_;   // the first failure (batches_' or the close's own)
  std::atomic<std::uint64_t> total_{0};
  std::atomic<std::int64_t> last_receive_ns_{0};

  // Writer thread only: the open chunk's records and message indexes.
  std::vector<std::uint8_t> chunk_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;   // channel: (log time, offset)
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::vector<ChunkIndex> chunk_indexes_;
  std::uint64_t message_start_ns_ = 0, message_end_ns_ = 0, messages_written_ = 0;
  SampleBatches batches_{mutex_};   // last: its thread stops before the rest goes
};

}  // namespace tandem::record
