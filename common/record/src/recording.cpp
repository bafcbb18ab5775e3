#include "tandem/record/recording.hpp"

#include <sqlite3.h>

#include <chrono>
#include <nlohmann/json.hpp>

namespace tandem::record {

namespace {
// rosbag2's sqlite3 storage schema (version 3), plus messages.source_timestamp.
constexpr const char* kSchema = R"sql(
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
INSERT INTO schema VALUES (3, 'tandem');
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                      data BLOB NOT NULL, source_timestamp INTEGER NOT NULL);
)sql";
}  // namespace

RecordingWriter::RecordingWriter(const std::filesystem::path& path) : path_(path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw RecordingError("recording '" + path.string() + "': cannot create it: " + why);
  }
  // The file only has to be whole once closed: no journal fsyncs while the flight runs.
  exec("PRAGMA journal_mode=MEMORY; PRAGMA synchronous=OFF;");
  exec(kSchema);
  if (sqlite3_prepare_v2(db_, "INSERT INTO messages(topic_id, timestamp, data, source_timestamp) VALUES (?, ?, ?, ?)", -1,
                         &insert_, nullptr) != SQLITE_OK) {
    throw RecordingError("recording '" + path.string() + "': " + sqlite3_errmsg(db_));
  }
  batches_.start([this](const std::vector<PendingSample>& batch) { flush(batch); });
}

RecordingWriter::~RecordingWriter() {
  try {
    close("{}");
  } catch (...) {
  }
}

void RecordingWriter::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : "unknown error";
    sqlite3_free(err);
    throw RecordingError("recording '" + path_.string() + "': " + why);
  }
}

int RecordingWriter::add_topic(const TopicInfo& topic) {
  if (topic.message_encoding != "cdr") {
    throw RecordingError("recording '" + path_.string() + "': topic " + topic.name + " is " + topic.message_encoding +
                         ": a .db3 recording holds CDR topics only (use .mcap)");
  }
  const std::string& name = topic.name;
  const std::string& type = topic.type;
  const std::string& qos_yaml = topic.qos_yaml;
  std::lock_guard lock(mutex_);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db_, "INSERT INTO topics(id, name, type, serialization_format, offered_qos_profiles) VALUES (?, ?, ?, 'cdr', ?)",
                     -1, &st, nullptr);
  const int id = static_cast<int>(topics_.size()) + 1;
  sqlite3_bind_int(st, 1, id);
  sqlite3_bind_text(st, 2, name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 3, type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 4, qos_yaml.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) throw RecordingError("recording '" + path_.string() + "': " + sqlite3_errmsg(db_));
  topics_.push_back({name, type, 0});
  return id;
}

void RecordingWriter::add_sample(int topic_id, std::int64_t receive_ns, std::int64_t source_ns, std::vector<std::uint8_t> data) {
  {
    std::lock_guard lock(mutex_);
    if (closed_ || topic_id < 1 || topic_id > static_cast<int>(topics_.size())) return;
    ++topics_[topic_id - 1].count;
    if (first_ns_ == 0 || receive_ns < first_ns_) first_ns_ = receive_ns;
    if (receive_ns > last_ns_) last_ns_ = receive_ns;
    batches_.push({topic_id, receive_ns, source_ns, std::move(data)});
  }
  total_.fetch_add(1, std::memory_order_relaxed);
  last_receive_ns_.store(receive_ns, std::memory_order_relaxed);
}

std::vector<TopicCount> RecordingWriter::counts() const {
  std::lock_guard lock(mutex_);
  return topics_;
}

void RecordingWriter::flush(const std::vector<PendingSample>& batch) {
  if (batch.empty()) return;
  exec("BEGIN");
  for (const auto& p : batch) {
    sqlite3_reset(insert_);
    sqlite3_bind_int(insert_, 1, p.topic_id);
    sqlite3_bind_int64(insert_, 2, p.receive_ns);
    sqlite3_bind_blob(insert_, 3, p.data.data(), static_cast<int>(p.data.size()), SQLITE_STATIC);
    sqlite3_bind_int64(insert_, 4, p.source_ns);
    if (sqlite3_step(insert_) != SQLITE_DONE) {
      const std::string why = sqlite3_errmsg(db_);
      exec("ROLLBACK");
      throw RecordingError("recording '" + path_.string() + "': cannot insert a sample: " + why);
    }
  }
  exec("COMMIT");
}

void RecordingWriter::close(const std::string& extra_metadata_json) {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    closed_ = true;
  }
  // A failed write goes into the metadata (write_error) and is thrown once the file is closed.
  batches_.stop_and_drain();
  error_ = batches_.error();

  nlohmann::json topics = nlohmann::json::array();
  std::uint64_t total = 0;
  for (const auto& t : topics_) {
    topics.push_back({{"topic_metadata", {{"name", t.name}, {"type", t.type}, {"serialization_format", "cdr"}}},
                      {"message_count", t.count}});
    total += t.count;
  }
  nlohmann::json info{{"version", 5},
                      {"storage_identifier", "sqlite3"},
                      {"duration", {{"nanoseconds", last_ns_ - first_ns_}}},
                      {"starting_time", {{"nanoseconds_since_epoch", first_ns_}}},
                      {"message_count", total},
                      {"topics_with_message_count", topics}};
  nlohmann::json doc{{"rosbag2_bagfile_information", info}};
  auto extra = nlohmann::json::parse(extra_metadata_json, nullptr, false);
  if (extra.is_object()) doc["tandem"] = extra;
  if (!error_.empty()) doc["tandem"]["write_error"] = error_;
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db_, "INSERT INTO metadata(metadata_version, metadata) VALUES (5, ?)", -1, &st, nullptr);
  const std::string text = doc.dump(1);
  sqlite3_bind_text(st, 1, text.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_step(st);
  sqlite3_finalize(st);
  sqlite3_finalize(insert_);
  insert_ = nullptr;
  sqlite3_close(db_);
  db_ = nullptr;
  if (!error_.empty()) throw RecordingError(error_);
}

}  // namespace tandem::record
