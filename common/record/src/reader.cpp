#include "tandem/record/reader.hpp"

#include <sqlite3.h>
#include <zlib.h>
#include <zstd.h>

#include <array>
#include <cstring>
#include <fstream>
#include <map>
#include <vector>

namespace tandem::record {

namespace {

constexpr std::array<std::uint8_t, 8> kMagic{0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMetadata = 0x0C, kDataEnd = 0x0F,
};

// Little-endian fields of one record's content; every read is bounds-checked.
class Fields {
 public:
  Fields(const std::uint8_t* data, std::size_t size, const std::string& where) : p_(data), end_(data + size), where_(where) {}
  template <class T>
  T num() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  std::string str() {
    const auto n = num<std::uint32_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(p_), n);
    p_ += n;
    return s;
  }
  std::map<std::string, std::string> map() {
    const auto n = num<std::uint32_t>();
    need(n);
    Fields inner(p_, n, where_);
    p_ += n;
    std::map<std::string, std::string> m;
    while (!inner.done()) {
      std::string key = inner.str();
      m[key] = inner.str();
    }
    return m;
  }
  std::span<const std::uint8_t> bytes(std::size_t n) {
    need(n);
    std::span<const std::uint8_t> s(p_, n);
    p_ += n;
    return s;
  }
  std::span<const std::uint8_t> rest() { return bytes(static_cast<std::size_t>(end_ - p_)); }
  bool done() const { return p_ >= end_; }

 private:
  void need(std::size_t n) const {
    if (static_cast<std::size_t>(end_ - p_) < n) throw RecordingError(where_ + ": a record ends before its fields");
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  const std::string& where_;
};

class McapReader : public Reader {
 public:
  explicit McapReader(const std::filesystem::path& path) : path_(path), where_("recording '" + path.string() + "'") {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw RecordingError(where_ + ": cannot open it");
    file_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (file_.size() < kMagic.size() || !std::equal(kMagic.begin(), kMagic.end(), file_.begin())) {
      throw RecordingError(where_ + ": not an MCAP file (no MCAP magic at the start)");
    }
    // The metadata first: the recorder writes it at close, after the messages.
    scan(false, [](const RecordedMessage&) {});
  }
  const nlohmann::json& metadata() const override { return metadata_; }
  void for_each(const std::function<void(const RecordedMessage&)>& on_message) override { scan(true, on_message); }

 private:
  struct ChannelInfo {
    std::string topic, type;
  };

  // The records of [data, data + size): a file's data section or a chunk's records.
  void records(const std::uint8_t* data, std::size_t size, bool messages, bool in_chunk,
               const std::function<void(const RecordedMessage&)>& on_message, bool& ended) {
    std::size_t at = 0;
    while (at < size && !ended) {
      if (size - at < 9) throw RecordingError(where_ + ": truncated (a record's header is cut off)");
      const std::uint8_t op = data[at];
      std::uint64_t length;
      std::memcpy(&length, data + at + 1, 8);
      if (length > size - at - 9) throw RecordingError(where_ + ": truncated (a record of " + std::to_string(length) + " bytes runs past the end)");
      Fields f(data + at + 9, static_cast<std::size_t>(length), where_);
      at += 9 + static_cast<std::size_t>(length);
      switch (op) {
        case kSchema: {
          const auto id = f.num<std::uint16_t>();
          schemas_[id] = f.str();
          break;
        }
        case kChannel: {
          const auto id = f.num<std::uint16_t>();
          const auto schema = f.num<std::uint16_t>();
          std::string topic = f.str();
          const auto it = schemas_.find(schema);
          channels_[id] = ChannelInfo{std::move(topic), it == schemas_.end() ? std::string() : it->second};
          break;
        }
        case kMessage: {
          if (!messages) break;
          const auto channel = f.num<std::uint16_t>();
          f.num<std::uint32_t>();   // sequence
          const auto log_time = f.num<std::uint64_t>();
          const auto publish_time = f.num<std::uint64_t>();
          const auto it = channels_.find(channel);
          if (it == channels_.end()) throw RecordingError(where_ + ": a message on channel " + std::to_string(channel) + ", which no Channel record defines before it");
          on_message(RecordedMessage{it->second.topic, it->second.type, static_cast<std::int64_t>(log_time),
                                     static_cast<std::int64_t>(publish_time), f.rest()});
          break;
        }
        case kChunk: {
          if (in_chunk) throw RecordingError(where_ + ": a chunk inside a chunk");
          if (!messages) break;   // the metadata pass skips the chunks
          f.num<std::uint64_t>();
          f.num<std::uint64_t>();
          const auto uncompressed_size = f.num<std::uint64_t>();
          const auto crc = f.num<std::uint32_t>();
          const std::string compression = f.str();
          const auto records_size = f.num<std::uint64_t>();
          const auto compressed = f.bytes(static_cast<std::size_t>(records_size));
          if (compression.empty()) {
            chunk_.assign(compressed.begin(), compressed.end());
          } else if (compression == "zstd") {
            chunk_.resize(static_cast<std::size_t>(uncompressed_size));
            const std::size_t n = ZSTD_decompress(chunk_.data(), chunk_.size(), compressed.data(), compressed.size());
            if (ZSTD_isError(n) || n != uncompressed_size) {
              throw RecordingError(where_ + ": a zstd chunk does not decompress to its " + std::to_string(uncompressed_size) + " bytes" +
                                   (ZSTD_isError(n) ? std::string(": ") + ZSTD_getErrorName(n) : std::string()));
            }
          } else {
            throw RecordingError(where_ + ": chunk compression '" + compression + "' is not supported: expected zstd or none");
          }
          if (crc != 0 && static_cast<std::uint32_t>(::crc32(0, chunk_.data(), static_cast<uInt>(chunk_.size()))) != crc) {
            throw RecordingError(where_ + ": a chunk's CRC-32 does not match its records (the file is damaged)");
          }
          const std::vector<std::uint8_t> records_of_chunk = std::move(chunk_);
          records(records_of_chunk.data(), records_of_chunk.size(), messages, true, on_message, ended);
          break;
        }
        case kMetadata: {
          if (f.str() != "tandem") break;
          for (const auto& [key, value] : f.map()) {
            const auto parsed = nlohmann::json::parse(value, nullptr, false);
            // Strings were written as they are; everything else as JSON text.
            metadata_[key] = parsed.is_discarded() || parsed.is_string() ? nlohmann::json(value) : parsed;
          }
          break;
        }
        case kDataEnd:
        case kFooter:
          ended = true;
          break;
        default:
          break;   // Header, indexes, statistics, attachments: not needed to read the messages
      }
    }
  }

  void scan(bool messages, const std::function<void(const RecordedMessage&)>& on_message) {
    schemas_.clear();
    channels_.clear();
    bool ended = false;
    records(file_.data() + kMagic.size(), file_.size() - kMagic.size(), messages, false, on_message, ended);
    if (!ended) throw RecordingError(where_ + ": truncated (no DataEnd record: the recorder did not close it)");
  }

  std::filesystem::path path_;
  std::string where_;
  std::vector<std::uint8_t> file_;
  std::vector<std::uint8_t> chunk_;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, ChannelInfo> channels_;
  nlohmann::json metadata_ = nlohmann::json::object();
};

class SqliteReader : public Reader {
 public:
  explicit SqliteReader(const std::filesystem::path& path) : where_("recording '" + path.string() + "'") {
    if (!std::filesystem::exists(path)) throw RecordingError(where_ + ": no such file");
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) fail("cannot open it");
    sqlite3_stmt* st = prepare("SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1");
    if (sqlite3_step(st) == SQLITE_ROW) {
      const auto doc = nlohmann::json::parse(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), nullptr, false);
      if (doc.is_object() && doc.contains("tandem") && doc["tandem"].is_object()) metadata_ = doc["tandem"];
    }
    sqlite3_finalize(st);
    st = prepare("SELECT id, name, type FROM topics");
    while (sqlite3_step(st) == SQLITE_ROW) {
      topics_[sqlite3_column_int(st, 0)] = {reinterpret_cast<const char*>(sqlite3_column_text(st, 1)),
                                            reinterpret_cast<const char*>(sqlite3_column_text(st, 2))};
    }
    sqlite3_finalize(st);
  }
  ~SqliteReader() override { sqlite3_close(db_); }
  const nlohmann::json& metadata() const override { return metadata_; }
  void for_each(const std::function<void(const RecordedMessage&)>& on_message) override {
    sqlite3_stmt* st = prepare("SELECT topic_id, timestamp, source_timestamp, data FROM messages ORDER BY timestamp, id");
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto it = topics_.find(sqlite3_column_int(st, 0));
      if (it == topics_.end()) continue;
      const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 3));
      on_message(RecordedMessage{it->second.first, it->second.second, sqlite3_column_int64(st, 1), sqlite3_column_int64(st, 2),
                                 std::span<const std::uint8_t>(data, static_cast<std::size_t>(sqlite3_column_bytes(st, 3)))});
    }
    sqlite3_finalize(st);
  }

 private:
  [[noreturn]] void fail(const std::string& what) {
    throw RecordingError(where_ + ": " + what + ": " + (db_ ? sqlite3_errmsg(db_) : "sqlite3"));
  }
  sqlite3_stmt* prepare(const char* sql) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &st, nullptr) != SQLITE_OK) fail("not a rosbag2 SQLite recording");
    return st;
  }
  std::string where_;
  sqlite3* db_ = nullptr;
  std::map<int, std::pair<std::string, std::string>> topics_;
  nlohmann::json metadata_ = nlohmann::json::object();
};

}  // namespace

std::unique_ptr<Reader> open_reader(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".mcap") return std::make_unique<McapReader>(path);
  if (ext == ".db3") return std::make_unique<SqliteReader>(path);
  throw RecordingError("recording '" + path.string() + "': extension '" + ext + "': expected .mcap (MCAP) or .db3 (rosbag2's SQLite layout)");
}

}  // namespace tandem::record
