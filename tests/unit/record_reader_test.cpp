// Reading recordings back: the CDR decoder is the encoder's inverse for every message type, and
// refuses bytes that are not a type's encoding with the reason; the MCAP and SQLite readers
// return what the writers wrote (every message, in order, its times and bytes, the metadata)
// and name what is wrong with a file that is not a recording.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <tuple>
#include <unistd.h>

#include "tandem/msg/messages.hpp"
#include "tandem/record/cdr.hpp"
#include "tandem/record/reader.hpp"

namespace rec = tandem::record;

namespace {

// Every member a distinct value (numbers, booleans, strings), so that a member read from the
// wrong place cannot compare equal.
struct Fill {
  double next = 1.0;
  template <class T>
  void operator()(const char*, T& v) { put(v); }
  template <class T>
  void put(T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      v = static_cast<long long>(next++) % 2 == 1;
    } else if constexpr (std::is_arithmetic_v<T>) {
      v = static_cast<T>(std::is_floating_point_v<T> ? next * 1.25 : static_cast<long long>(next) % 100 + 1);
      next += 1.0;
    } else if constexpr (std::is_same_v<T, std::string>) {
      v = "s" + std::to_string(static_cast<int>(next++));
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (auto& e : v) put(e);
    } else {
      v.visit(*this);
    }
  }
};

std::filesystem::path temp(const std::string& ext) {
  return std::filesystem::temp_directory_path() / ("tandem_reader_test_" + std::to_string(::getpid()) + ext);
}

}  // namespace

TEST(CdrReader, DecodesWhatTheEncoderWroteForEveryMessageType) {
  std::apply([](auto... sample) {
    (([&] {
       using T = decltype(sample);
       T original{};
       Fill fill;
       original.visit(fill);
       const auto bytes = rec::encode_cdr(original);
       std::string error;
       const auto decoded = rec::decode_cdr<T>(bytes, &error);
       ASSERT_TRUE(decoded) << T::kTypeName << ": " << error;
       // Encoding the decoded sample gives the same bytes: every member came back.
       EXPECT_EQ(rec::encode_cdr(*decoded), bytes) << T::kTypeName;
     }()), ...);
  }, tandem::msg::AllMessages{});
}

TEST(CdrReader, AcceptsTheEncapsulationsPaddingAndRefusesWhatIsNotTheType) {
  tandem::msg::HumanWrench w{};
  w.force_n = {1.0, -2.0, 3.5};
  w.tared = true;
  auto bytes = rec::encode_cdr(w);
  bytes.insert(bytes.end(), 3, 0);   // a vendor pads the payload to 4 bytes
  const auto decoded = rec::decode_cdr<tandem::msg::HumanWrench>(bytes);
  ASSERT_TRUE(decoded);
  EXPECT_EQ(decoded->force_n[2], 3.5);
  EXPECT_TRUE(decoded->tared);
  std::string error;
  const std::vector<std::uint8_t> short_bytes(bytes.begin(), bytes.begin() + 20);
  EXPECT_FALSE(rec::decode_cdr<tandem::msg::HumanWrench>(short_bytes, &error));
  EXPECT_NE(error.find("ends after 20 bytes"), std::string::npos) << error;
  auto big_endian = bytes;
  big_endian[1] = 0x00;
  EXPECT_FALSE(rec::decode_cdr<tandem::msg::HumanWrench>(big_endian, &error));
  EXPECT_NE(error.find("expected CDR_LE"), std::string::npos) << error;
}

class Formats : public ::testing::TestWithParam<std::string> {};

TEST_P(Formats, EveryMessageInOrderWithItsTimesBytesAndTheMetadata) {
  const auto path = temp(GetParam());
  std::vector<std::vector<std::uint8_t>> written;
  {
    auto writer = rec::open_writer(path);
    const int state = writer->add_topic({"tandem/state", "tandem::PlantState", "", "idl"});
    const int ref = writer->add_topic({"tandem/reference", "tandem::Reference", "", "idl"});
    for (int i = 0; i < 3000; ++i) {
      tandem::msg::PlantState s{};
      s.header.step = i;
      s.position_m = {0.001 * i, 0.0, 1.5};
      written.push_back(rec::encode_cdr(s));
      writer->add_sample(i % 3 == 0 ? ref : state, 1'000'000 + i, 900'000 + i, written.back());
    }
    writer->close(R"({"mode": "lockstep", "dt_s": 0.001, "vendors": {"plant": "cyclonedds"}})");
  }
  auto reader = rec::open_reader(path);
  EXPECT_EQ(reader->metadata()["mode"], "lockstep");
  EXPECT_EQ(reader->metadata()["dt_s"], 0.001);
  EXPECT_EQ(reader->metadata()["vendors"]["plant"], "cyclonedds");
  int i = 0;
  reader->for_each([&](const rec::RecordedMessage& m) {
    ASSERT_LT(i, 3000);
    EXPECT_EQ(m.topic, i % 3 == 0 ? "tandem/reference" : "tandem/state") << i;
    EXPECT_EQ(m.type, i % 3 == 0 ? "tandem::Reference" : "tandem::PlantState") << i;
    EXPECT_EQ(m.receive_ns, 1'000'000 + i);
    EXPECT_EQ(m.source_ns, 900'000 + i);
    EXPECT_TRUE(std::equal(m.data.begin(), m.data.end(), written[static_cast<std::size_t>(i)].begin(),
                           written[static_cast<std::size_t>(i)].end())) << i;
    ++i;
  });
  EXPECT_EQ(i, 3000);
  std::filesystem::remove(path);
}

INSTANTIATE_TEST_SUITE_P(McapAndSqlite, Formats, ::testing::Values(".mcap", ".db3"));

TEST(Reader, NamesWhatIsWrongWithAFile) {
  const auto expect_error = [](const std::filesystem::path& path, const std::string& part) {
    try {
      rec::open_reader(path)->for_each([](const rec::RecordedMessage&) {});
      ADD_FAILURE() << path << ": no error";
    } catch (const rec::RecordingError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  };
  const auto text = temp(".mcap");
  std::ofstream(text) << "not an mcap file";
  expect_error(text, "not an MCAP file");
  // A recording cut off in the middle (its recorder killed before close).
  {
    auto writer = rec::open_writer(text);
    const int id = writer->add_topic({"tandem/state", "tandem::PlantState", "", "idl"});
    for (int i = 0; i < 100; ++i) writer->add_sample(id, i, i, rec::encode_cdr(tandem::msg::PlantState{}));
    writer->close("{}");
  }
  std::filesystem::resize_file(text, std::filesystem::file_size(text) / 2);
  expect_error(text, "truncated");
  std::filesystem::remove(text);
  expect_error(temp(".db3"), "no such file");
  expect_error(temp(".csv"), "expected .mcap (MCAP) or .db3");
}
