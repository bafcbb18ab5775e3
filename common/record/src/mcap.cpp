#include "tandem/record/mcap.hpp"

#include "tandem/msg/idl_text.hpp"
#include "tandem/record/recording.hpp"

#include <zlib.h>
#include <zstd.h>

#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>

namespace tandem::record {

namespace {
// MCAP's records (https://mcap.dev/spec): opcode, uint64 length, content; little-endian.
enum Op : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B, kMetadata = 0x0C, kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E, kDataEnd = 0x0F,
};
constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::size_t kChunkBytes = 4u << 20;
constexpr std::int64_t kChunkSpanNs = 1'000'000'000;
constexpr int kZstdLevel = 3;

/// One record's content, built field by field.
class Record {
 public:
  explicit Record(std::uint8_t op) : op_(op) {}
  Record& u8(std::uint8_t v) { return raw(&v, 1); }
  Record& u16(std::uint16_t v) { return raw(&v, 2); }
  Record& u32(std::uint32_t v) { return raw(&v, 4); }
  Record& u64(std::uint64_t v) { return raw(&v, 8); }
  Record& str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    return raw(s.data(), s.size());
  }
  /// uint32 byte length, then the bytes.
  Record& bytes32(const std::string& s) { return str(s); }
  Record& map(const std::map<std::string, std::string>& m) {
    Record inner(0);
    for (const auto& [k, v] : m) inner.str(k).str(v);
    u32(static_cast<std::uint32_t>(inner.body_.size()));
    return raw(inner.body_.data(), inner.body_.size());
  }
  Record& raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    body_.insert(body_.end(), b, b + n);
    return *this;
  }
  const std::vector<std::uint8_t>& body() const { return body_; }
  /// Opcode, length, content.
  std::vector<std::uint8_t> framed() const {
    std::vector<std::uint8_t> out(9 + body_.size());
    out[0] = op_;
    const std::uint64_t n = body_.size();
    std::memcpy(out.data() + 1, &n, 8);
    if (!body_.empty()) std::memcpy(out.data() + 9, body_.data(), body_.size());
    return out;
  }

 private:
  std::uint8_t op_;
  std::vector<std::uint8_t> body_;
};

std::uint32_t crc32_of(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0) {
  // zlib's crc32 is the CRC-32 MCAP names (IEEE 802.3, as in zip and PNG).
  while (size > 0) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    crc = static_cast<std::uint32_t>(::crc32(crc, data, n));
    data += n;
    size -= n;
  }
  return crc;
}
}  // namespace

const std::string& omgidl_schema_text() {
  // Built once: the IDL is fixed at build time.
  static const std::string text = [] {
    std::string common, rest;
    for (const auto& [file, text] : msg::kIdlFiles) {
      std::string kept;
      std::size_t at = 0;
      const std::string all(text);
      while (at < all.size()) {
        std::size_t end = all.find('\n', at);
        if (end == std::string::npos) end = all.size();
        const std::string line = all.substr(at, end - at);
        if (line.rfind("#include", 0) != 0) kept += line + "\n";
        at = end + 1;
      }
      (std::string(file) == "common.idl" ? common : rest) += kept;
    }
    return common + rest;
  }();
  return text;
}

McapWriter::McapWriter(const std::filesystem::path& path) : path_(path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw RecordingError("recording '" + path.string() + "': cannot create it: " + std::strerror(errno));
  {
    std::lock_guard file_lock(file_mutex_);
    write(std::vector<std::uint8_t>(std::begin(kMagic), std::end(kMagic)));
    write(Record(kHeader).str("").str("tandem").framed());
  }
  batches_.start([this](const std::vector<PendingSample>& batch) { append(batch); });
}

McapWriter::~McapWriter() {
  try {
    close("{}");
  } catch (...) {
  }
}

// The caller holds file_mutex_ (offsets must follow each other as the records do).
void McapWriter::write(const std::vector<std::uint8_t>& bytes) {
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    throw RecordingError("recording '" + path_.string() + "': write failed: " + std::strerror(errno));
  }
  offset_ += bytes.size();
}

std::vector<std::uint8_t> McapWriter::schema_record(std::uint16_t id) const {
  return Record(kSchema).u16(id).str(schema_types_[id - 1]).str(schema_encodings_[id - 1]).bytes32(schema_idl_[id - 1]).framed();
}

std::vector<std::uint8_t> McapWriter::channel_record(std::uint16_t id) const {
  const Channel& c = channels_[id - 1];
  return Record(kChannel).u16(id).u16(c.schema_id).str(c.topic.name).str(c.topic.message_encoding).map({{"offered_qos_profiles", c.topic.qos_yaml}}).framed();
}

int McapWriter::add_topic(const TopicInfo& topic) {
  std::lock_guard lock(mutex_);
  std::lock_guard file_lock(file_mutex_);
  if (closed_) throw RecordingError("recording '" + path_.string() + "': add_topic after close");
  if (channels_.size() >= 0xFFFF) throw RecordingError("recording '" + path_.string() + "': more than 65535 topics");
  auto [it, added] = schema_ids_.emplace(topic.type, static_cast<std::uint16_t>(schema_types_.size() + 1));
  if (added) {
    schema_types_.push_back(topic.type);
    schema_idl_.push_back(topic.idl);
    schema_encodings_.push_back(topic.schema_encoding);
    write(schema_record(it->second));
  }
  channels_.push_back({topic, it->second});
  const auto id = static_cast<std::uint16_t>(channels_.size());
  // Before any message (samples flow only after every topic is added): in the data section.
  write(channel_record(id));
  return id;
}

void McapWriter::add_sample(int topic_id, std::int64_t receive_ns, std::int64_t source_ns, std::vector<std::uint8_t> data) {
  {
    std::lock_guard lock(mutex_);
    if (closed_ || topic_id < 1 || topic_id > static_cast<int>(channels_.size())) return;
    ++channels_[topic_id - 1].count;
    batches_.push({topic_id, receive_ns, source_ns, std::move(data)});
  }
  total_.fetch_add(1, std::memory_order_relaxed);
  last_receive_ns_.store(receive_ns, std::memory_order_relaxed);
}

std::vector<TopicCount> McapWriter::counts() const {
  std::lock_guard lock(mutex_);
  std::vector<TopicCount> out;
  for (const Channel& c : channels_) out.push_back({c.topic.name, c.topic.type, c.count});
  return out;
}

void McapWriter::append(const std::vector<PendingSample>& batch) {
  for (const PendingSample& p : batch) {
    const auto channel = static_cast<std::uint16_t>(p.topic_id);
    const auto log_ns = static_cast<std::uint64_t>(p.receive_ns);
    if (chunk_.empty()) chunk_start_ns_ = chunk_end_ns_ = log_ns;
    std::uint32_t sequence;
    {
      std::lock_guard lock(mutex_);
      Channel& c = channels_[channel - 1];
      sequence = ++c.sequence;
      ++c.written;
    }
    chunk_index_[channel].emplace_back(log_ns, chunk_.size());
    const auto rec = Record(kMessage).u16(channel).u32(sequence).u64(log_ns).u64(static_cast<std::uint64_t>(p.source_ns))
                         .raw(p.data.data(), p.data.size()).framed();
    chunk_.insert(chunk_.end(), rec.begin(), rec.end());
    chunk_start_ns_ = std::min(chunk_start_ns_, log_ns);
    chunk_end_ns_ = std::max(chunk_end_ns_, log_ns);
    if (messages_written_ == 0 || log_ns < message_start_ns_) message_start_ns_ = log_ns;
    message_end_ns_ = std::max(message_end_ns_, log_ns);
    ++messages_written_;
    if (chunk_.size() >= kChunkBytes || static_cast<std::int64_t>(chunk_end_ns_ - chunk_start_ns_) >= kChunkSpanNs) flush_chunk();
  }
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  std::vector<std::uint8_t> compressed(ZSTD_compressBound(chunk_.size()));
  const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), kZstdLevel);
  if (ZSTD_isError(n)) throw RecordingError("recording '" + path_.string() + "': zstd: " + ZSTD_getErrorName(n));
  compressed.resize(n);

  std::lock_guard file_lock(file_mutex_);
  ChunkIndex ci{};
  ci.start_ns = chunk_start_ns_;
  ci.end_ns = chunk_end_ns_;
  ci.offset = offset_;
  ci.compressed = n;
  ci.uncompressed = chunk_.size();
  Record chunk(kChunk);
  chunk.u64(chunk_start_ns_).u64(chunk_end_ns_).u64(chunk_.size()).u32(crc32_of(chunk_.data(), chunk_.size())).str("zstd");
  chunk.u64(n).raw(compressed.data(), n);
  const auto framed = chunk.framed();
  write(framed);
  ci.length = framed.size();

  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    Record index(kMessageIndex);
    index.u16(channel).u32(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) index.u64(t).u64(off);
    ci.index_offsets[channel] = offset_;
    write(index.framed());
  }
  ci.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  chunk_index_.clear();
}

void McapWriter::close(const std::string& metadata_json) {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    closed_ = true;
  }
  batches_.stop_and_drain();
  error_ = batches_.error();
  try {
    flush_chunk();
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = e.what();
  }

  // The run's metadata: one record, every member of the object an entry.
  std::lock_guard file_lock(file_mutex_);
  std::map<std::string, std::string> entries;
  const auto doc = nlohmann::json::parse(metadata_json, nullptr, false);
  if (doc.is_object()) {
    for (const auto& [key, value] : doc.items()) entries[key] = value.is_string() ? value.get<std::string>() : value.dump();
  }
  if (!error_.empty()) entries["write_error"] = error_;
  const std::uint64_t metadata_offset = offset_;
  const auto metadata = Record(kMetadata).str("tandem").map(entries).framed();
  write(metadata);
  write(Record(kDataEnd).u32(0).framed());   // data section CRC not computed (0, as the spec allows)

  // Summary: groups of one opcode each, then their offsets.
  const std::uint64_t summary_start = offset_;
  std::vector<std::uint8_t> summary;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t op, const std::vector<std::vector<std::uint8_t>>& records) {
    if (records.empty()) return;
    const std::uint64_t start = summary_start + summary.size();
    for (const auto& r : records) summary.insert(summary.end(), r.begin(), r.end());
    groups.emplace_back(op, start, summary_start + summary.size() - start);
  };
  std::vector<std::vector<std::uint8_t>> schemas, channels, chunk_indexes;
  for (std::uint16_t id = 1; id <= schema_types_.size(); ++id) schemas.push_back(schema_record(id));
  for (std::uint16_t id = 1; id <= channels_.size(); ++id) channels.push_back(channel_record(id));
  group(kSchema, schemas);
  group(kChannel, channels);

  Record stats(kStatistics);
  stats.u64(messages_written_).u16(static_cast<std::uint16_t>(schema_types_.size())).u32(static_cast<std::uint32_t>(channels_.size()));
  stats.u32(0).u32(1).u32(static_cast<std::uint32_t>(chunk_indexes_.size()));
  stats.u64(message_start_ns_).u64(message_end_ns_);
  Record counts(0);
  for (std::uint16_t id = 1; id <= channels_.size(); ++id) counts.u16(id).u64(channels_[id - 1].written);
  stats.u32(static_cast<std::uint32_t>(counts.body().size())).raw(counts.body().data(), counts.body().size());
  group(kStatistics, {stats.framed()});

  for (const ChunkIndex& ci : chunk_indexes_) {
    Record r(kChunkIndex);
    r.u64(ci.start_ns).u64(ci.end_ns).u64(ci.offset).u64(ci.length);
    Record offsets(0);
    for (const auto& [channel, off] : ci.index_offsets) offsets.u16(channel).u64(off);
    r.u32(static_cast<std::uint32_t>(offsets.body().size())).raw(offsets.body().data(), offsets.body().size());
    r.u64(ci.index_length).str("zstd").u64(ci.compressed).u64(ci.uncompressed);
    chunk_indexes.push_back(r.framed());
  }
  group(kChunkIndex, chunk_indexes);
  group(kMetadataIndex, {Record(kMetadataIndex).u64(metadata_offset).u64(metadata.size()).str("tandem").framed()});

  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [op, start, length] : groups) {
    const auto r = Record(kSummaryOffset).u8(op).u64(start).u64(length).framed();
    summary.insert(summary.end(), r.begin(), r.end());
  }
  // The footer: its CRC covers the summary section and the footer up to the CRC itself.
  Record footer(kFooter);
  footer.u64(summary_start).u64(summary_offset_start);
  std::vector<std::uint8_t> footer_bytes(1 + 8);
  footer_bytes[0] = kFooter;
  const std::uint64_t footer_length = footer.body().size() + 4;
  std::memcpy(footer_bytes.data() + 1, &footer_length, 8);
  footer_bytes.insert(footer_bytes.end(), footer.body().begin(), footer.body().end());
  std::uint32_t crc = crc32_of(summary.data(), summary.size());
  crc = crc32_of(footer_bytes.data(), footer_bytes.size(), crc);
  footer_bytes.resize(footer_bytes.size() + 4);
  std::memcpy(footer_bytes.data() + footer_bytes.size() - 4, &crc, 4);

  try {
    write(summary);
    write(footer_bytes);
    write(std::vector<std::uint8_t>(std::begin(kMagic), std::end(kMagic)));
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = e.what();
  }
  if (std::fclose(file_) != 0 && error_.empty()) error_ = "recording '" + path_.string() + "': close failed: " + std::strerror(errno);
  file_ = nullptr;
  if (!error_.empty()) throw RecordingError(error_);
}

std::unique_ptr<Writer> open_writer(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".mcap") return std::make_unique<McapWriter>(path);
  if (ext == ".db3") return std::make_unique<RecordingWriter>(path);
  throw RecordingError("recording '" + path.string() + "': extension '" + ext +
                       "': expected .mcap (MCAP) or .db3 (rosbag2's SQLite layout)");
}

}  // namespace tandem::record
