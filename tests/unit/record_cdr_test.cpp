// The CDR encoder against byte layouts worked out by hand from the XCDR1 rules (alignment
// relative to the end of the encapsulation header), for each kind of member the IDL uses.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sqlite3.h>
#include <unistd.h>

#include "tandem/msg/messages.hpp"
#include "tandem/record/cdr.hpp"
#include "tandem/record/recording.hpp"

using tandem::record::encode_cdr;

namespace {
template <class T>
T at(const std::vector<std::uint8_t>& b, std::size_t offset) {
  T v{};
  std::memcpy(&v, b.data() + offset, sizeof(T));
  return v;
}
}  // namespace

TEST(Cdr, HeaderIsEncapsulationThenThreeAlignedIntegers) {
  tandem::msg::Header h{7, -5, 123456789012345};
  const auto b = encode_cdr(h);
  ASSERT_EQ(b.size(), 4u + 24u);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x01);   // CDR_LE
  EXPECT_EQ(b[2], 0x00);
  EXPECT_EQ(b[3], 0x00);
  EXPECT_EQ(at<std::uint64_t>(b, 4), 7u);
  EXPECT_EQ(at<std::int64_t>(b, 12), -5);
  EXPECT_EQ(at<std::int64_t>(b, 20), 123456789012345);
}

TEST(Cdr, KeyByteBeforeHeaderIsPaddedToEight) {
  tandem::msg::RotorCmd c;
  c.uav_id = 2;
  c.header.step = 42;
  c.rotor_speed_radps = {1.5, 2.5, 3.5, 4.5};
  c.mode = 3;
  const auto b = encode_cdr(c);
  // uav_id at 0, 7 pad bytes, header at 8..31, 4 doubles at 32..63, mode at 64.
  ASSERT_EQ(b.size(), 4u + 65u);
  EXPECT_EQ(b[4], 2);
  for (int i = 1; i < 8; ++i) EXPECT_EQ(b[4 + i], 0) << i;
  EXPECT_EQ(at<std::int64_t>(b, 4 + 24), 42);
  EXPECT_EQ(at<double>(b, 4 + 32), 1.5);
  EXPECT_EQ(at<double>(b, 4 + 56), 4.5);
  EXPECT_EQ(b[4 + 64], 3);
}

TEST(Cdr, StringsCarryLengthWithNulAndRealignAfter) {
  tandem::msg::Heartbeat hb;
  hb.service = "ab";
  hb.header.seq = 1;
  hb.vendor = "";
  hb.pid = 99;
  const auto b = encode_cdr(hb);
  // service: length 3 at 0, "ab\0" at 4..6; header aligned to 8.
  EXPECT_EQ(at<std::uint32_t>(b, 4), 3u);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(b.data() + 8), 2), "ab");
  EXPECT_EQ(b[4 + 6], 0);
  EXPECT_EQ(at<std::uint64_t>(b, 4 + 8), 1u);
  // vendor "" right after the header (offset 32): length 1, one NUL; pid aligned to 4 -> 40.
  EXPECT_EQ(at<std::uint32_t>(b, 4 + 32), 1u);
  EXPECT_EQ(b[4 + 36], 0);
  EXPECT_EQ(at<std::uint32_t>(b, 4 + 40), 99u);
}

TEST(Cdr, BooleansAreOneByte) {
  tandem::msg::Allocation a;
  a.rotor_saturated = {true, false, true, false};
  a.uav_count = 2;
  const auto b = encode_cdr(a);
  // uav_id 0, header 8..31, 1 + 3 + 1 + 3 doubles = 8 doubles 32..95, bools 96..99, count 100.
  ASSERT_EQ(b.size(), 4u + 101u);
  EXPECT_EQ(b[4 + 96], 1);
  EXPECT_EQ(b[4 + 97], 0);
  EXPECT_EQ(b[4 + 98], 1);
  EXPECT_EQ(b[4 + 100], 2);
}

TEST(Recording, WritesRosbag2TablesAndEveryQueuedSample) {
  const auto path = std::filesystem::temp_directory_path() / ("tandem_record_test_" + std::to_string(::getpid()) + ".db3");
  {
    tandem::record::RecordingWriter rec(path);
    const int id = rec.add_topic("tandem/state", "tandem::PlantState", "- reliability: reliable\n");
    for (int i = 0; i < 500; ++i) rec.add_sample(id, 1000 + i, 900 + i, {0x00, 0x01, 0x00, 0x00, std::uint8_t(i)});
    rec.close(R"({"mode": "lockstep"})");
    EXPECT_EQ(rec.samples(), 500u);
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const auto scalar = [db](const char* sql) {
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, sql, -1, &st, nullptr);
    std::string out;
    if (sqlite3_step(st) == SQLITE_ROW) out = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    return out;
  };
  EXPECT_EQ(scalar("SELECT COUNT(*) FROM messages"), "500");
  EXPECT_EQ(scalar("SELECT MIN(timestamp) || ',' || MAX(source_timestamp) FROM messages"), "1000,1399");
  EXPECT_EQ(scalar("SELECT name || ',' || type || ',' || serialization_format FROM topics"), "tandem/state,tandem::PlantState,cdr");
  const auto meta = nlohmann::json::parse(scalar("SELECT metadata FROM metadata"));
  EXPECT_EQ(meta["rosbag2_bagfile_information"]["message_count"], 500);
  EXPECT_EQ(meta["rosbag2_bagfile_information"]["duration"]["nanoseconds"], 499);
  EXPECT_EQ(meta["tandem"]["mode"], "lockstep");
  sqlite3_close(db);
  std::filesystem::remove(path);
}

TEST(Recording, UnwritablePathIsNamed) {
  try {
    tandem::record::RecordingWriter rec("/proc/no/such/dir/x.db3");
    FAIL() << "no error";
  } catch (const tandem::record::RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/no/such/dir/x.db3"), std::string::npos) << e.what();
  }
}
