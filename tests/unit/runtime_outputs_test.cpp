// runtime::TrajectoryStream: every value is written as printf's "%.17g" would write it (the
// text tools/tandem_cli/record.py writes too, so that a trajectory rebuilt from a recording is
// the same bytes), for ordinary values, random bit patterns, NaN and the infinities.
#include "tandem/runtime/outputs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace tandem {
namespace {

std::string printf_17g(double value) {
  char text[64];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

TEST(TrajectoryStream, WritesEveryValueAsPrintfsSeventeenDigits) {
  std::vector<double> values = {0.0, -0.0, 1.0, 0.1, 1e16, 1e17, 1e-5, 1e-4, 123456789012345678.0,
                                5e-324, std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                                std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN(),
                                std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> physical(-100.0, 100.0);
  for (int i = 0; i < 20000; ++i) {
    values.push_back(physical(rng));
    values.push_back(std::round(physical(rng) * 1000.0) / 1000.0);
    const std::uint64_t bits = rng();
    double any;
    std::memcpy(&any, &bits, sizeof any);
    values.push_back(any);
  }
  const auto path = std::filesystem::temp_directory_path() / ("tandem-outputs-test-" + std::to_string(::getpid()) + ".csv");
  constexpr std::size_t kColumns = 8;
  std::vector<std::string> columns;
  for (std::size_t c = 0; c < kColumns; ++c) columns.push_back("c" + std::to_string(c));
  std::string expected = "c0,c1,c2,c3,c4,c5,c6,c7\n";
  {
    runtime::TrajectoryStream stream(path, columns);
    for (std::size_t i = 0; i + kColumns <= values.size(); i += kColumns) {
      std::vector<double> row(values.begin() + static_cast<std::ptrdiff_t>(i), values.begin() + static_cast<std::ptrdiff_t>(i + kColumns));
      stream.append(row);
      for (std::size_t c = 0; c < kColumns; ++c) expected += (c ? "," : "") + printf_17g(row[c]);
      expected += '\n';
    }
    stream.close();
  }
  std::ifstream in(path, std::ios::binary);
  std::stringstream written;
  written << in.rdbuf();
  std::filesystem::remove(path);
  ASSERT_EQ(written.str().size(), expected.size());
  EXPECT_TRUE(written.str() == expected) << "the trajectory's text differs from printf's %.17g";
}

// What a killed process leaves: every appended row reaches the file while the stream is open,
// without close() (the writer thread flushes each row as it comes; waited for up to 10 s).
TEST(TrajectoryStream, AppendedRowsReachTheFileBeforeClose) {
  const auto path = std::filesystem::temp_directory_path() / ("tandem-outputs-open-" + std::to_string(::getpid()) + ".csv");
  runtime::TrajectoryStream stream(path, {"t_s", "x_m"});
  for (int i = 0; i < 3; ++i) stream.append({0.001 * i, 1.5});
  const std::string expected = "t_s,x_m\n0,1.5\n0.001,1.5\n0.002,1.5\n";
  std::string written;
  for (int attempt = 0; attempt < 1000 && written != expected; ++attempt) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    written = text.str();
    if (written != expected) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(written, expected);
  EXPECT_EQ(stream.rows(), 3u);
  stream.close();
  EXPECT_THROW(stream.append({1.0, 2.0}), std::runtime_error);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace tandem
