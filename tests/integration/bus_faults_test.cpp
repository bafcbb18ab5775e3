// Fault injection over real DDS, on each vendor: a writer and a reader participant in this
// process (loopback-only default profile), the reader decorated by the installed fault plan.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tandem/bus/bus.hpp"
#include "tandem/bus/faults.hpp"
#include "tandem/msg/messages.hpp"

namespace bus = tandem::bus;
namespace msg = tandem::msg;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

// CTest gives every test executable its own TANDEM_DOMAIN_ID; a manual run gets a fixed one.
const int kDomain = [] {
  setenv("TANDEM_DOMAIN_ID", "121", /*overwrite=*/0);
  return bus::resolve_domain_id();
}();

const std::string kTopic = "tandem/rotor_cmd";
constexpr double kDt = 0.001;

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

msg::RotorCmd command(int64_t step) {
  msg::RotorCmd c;
  c.uav_id = 1;
  c.mode = 2;
  c.header.seq = static_cast<uint64_t>(step + 1);
  c.header.stamp_ns = 1'700'000'000'000'000'000 + step;
  c.header.step = step;
  for (std::size_t i = 0; i < 4; ++i) c.rotor_speed_radps[i] = 600.0 + static_cast<double>(step) + 0.25 * static_cast<double>(i);
  return c;
}

struct Received {
  std::mutex mutex;
  std::vector<msg::RotorCmd> samples;
  std::vector<Clock::time_point> at;
  void add(const msg::RotorCmd& s) {
    std::lock_guard lock(mutex);
    samples.push_back(s);
    at.push_back(Clock::now());
  }
  std::size_t size() {
    std::lock_guard lock(mutex);
    return samples.size();
  }
};

// Writer and reader on separate participants, as between two services. The reader subscribes
// with on_sample after the plan of the test was installed.
class Link {
 public:
  Link(bus::Vendor vendor, Received& received) {
    bus::ParticipantConfig wc, rc;   // default network profile: loopback only
    wc.domain_id = rc.domain_id = kDomain;
    wc.name = "faults-writer";
    rc.name = "faults-reader";
    writer_participant_.emplace(bus::Participant::create(vendor, wc));
    reader_participant_.emplace(bus::Participant::create(vendor, rc));
    bus::Qos qos;
    qos.reliability = bus::Reliability::reliable;
    qos.history_depth = 1000;   // nothing may be lost but what the plan drops
    writer = writer_participant_->writer<msg::RotorCmd>(kTopic, qos);
    reader = std::make_unique<bus::Reader<msg::RotorCmd>>(reader_participant_->reader<msg::RotorCmd>(kTopic, qos));
    reader->on_sample([&received](const msg::RotorCmd& s, const bus::SampleInfo&) { received.add(s); });
    if (!writer.wait_for_readers(1, 10s) || !reader->wait_for_writers(1, 10s)) {
      throw std::runtime_error("writer and reader did not match within 10 s");
    }
  }
  ~Link() {
    reader.reset();
    writer = {};
  }

  /// Writes steps [0, n) about 1 ms apart; returns when each was written.
  std::vector<Clock::time_point> write_steps(int64_t n) {
    std::vector<Clock::time_point> sent;
    for (int64_t k = 0; k < n; ++k) {
      sent.push_back(Clock::now());
      writer.write(command(k));
      std::this_thread::sleep_for(1ms);
    }
    return sent;
  }

  bus::Writer<msg::RotorCmd> writer;
  std::unique_ptr<bus::Reader<msg::RotorCmd>> reader;

 private:
  std::optional<bus::Participant> writer_participant_, reader_participant_;
};

class BusFaults : public ::testing::TestWithParam<bus::Vendor> {
 protected:
  void SetUp() override {
    bus::clear_fault_plan();
    bus::reset_fault_counters();
    try {
      bus::ParticipantConfig c;
      c.domain_id = kDomain;
      c.name = "faults-probe";
      bus::Participant::create(GetParam(), c);
    } catch (const bus::BusError& e) {
      if (std::string(e.what()).find("cannot load the") != std::string::npos) GTEST_SKIP() << e.what();
      throw;
    }
  }
  void TearDown() override { bus::clear_fault_plan(); }

  static void install(const std::string& specs) { bus::install_fault_plan(bus::FaultPlan::parse(specs), kDt); }
  static bus::FaultCounters counters() { return bus::fault_counters_by_topic()[kTopic]; }
};

}  // namespace

TEST_P(BusFaults, CorruptsExactlyTheSamplesInTheWindow) {
  install("corrupt:rotor_cmd@0.02+0.03");   // steps 20..49
  Received got;
  Link link(GetParam(), got);
  link.write_steps(80);
  ASSERT_TRUE(eventually([&] { return got.size() == 80; }, 10s)) << got.size() << " of 80 samples";

  int corrupted = 0;
  for (int64_t k = 0; k < 80; ++k) {
    const auto& s = got.samples[static_cast<std::size_t>(k)];
    const auto original = command(k);
    ASSERT_EQ(s.header.step, k) << "order";
    EXPECT_EQ(s.header, original.header) << "the header is left intact";
    EXPECT_EQ(s.uav_id, original.uav_id);
    EXPECT_EQ(s.mode, original.mode);
    if (k < 20 || k >= 50) {
      EXPECT_EQ(s, original) << "step " << k << " is outside the window";
      continue;
    }
    const double expected = bus::corruption_value(static_cast<bus::Corruption>(corrupted++ % 4));
    for (double v : s.rotor_speed_radps) {
      if (std::isnan(expected)) {
        EXPECT_TRUE(std::isnan(v)) << "step " << k;
      } else {
        EXPECT_EQ(v, expected) << "step " << k;
      }
    }
  }
  EXPECT_EQ(corrupted, 30);
  EXPECT_EQ(counters(), (bus::FaultCounters{0, 30, 0}));
}

TEST_P(BusFaults, DelayHoldsSamplesAtLeastTheDelayAndKeepsOrder) {
  install("delay:tandem/rotor_cmd@0.01=20");   // from step 10 on
  Received got;
  Link link(GetParam(), got);
  const auto sent = link.write_steps(40);
  ASSERT_TRUE(eventually([&] { return got.size() == 40; }, 10s)) << got.size() << " of 40 samples";

  auto fastest_before = Clock::duration::max();
  for (std::size_t i = 0; i < 40; ++i) {
    ASSERT_EQ(got.samples[i].header.step, static_cast<int64_t>(i)) << "order";
    EXPECT_EQ(got.samples[i], command(static_cast<int64_t>(i))) << "a delay does not change the sample";
    const auto latency = got.at[i] - sent[i];
    if (i >= 10) {
      EXPECT_GE(latency, 20ms) << "step " << i << " arrived after "
                               << std::chrono::duration<double, std::milli>(latency).count() << " ms";
    } else {
      fastest_before = std::min(fastest_before, latency);
    }
  }
  EXPECT_LT(fastest_before, 20ms) << "samples before the start time are not delayed";
  EXPECT_EQ(counters(), (bus::FaultCounters{0, 0, 30}));
}

TEST_P(BusFaults, DropsTheDeterministicShareOfTheWindow) {
  install("drop:rotor_cmd@0.1+0.2=0.5");   // steps 100..299
  const auto faults = bus::detail::faults_for_topic(kTopic);
  ASSERT_NE(faults, nullptr);
  std::vector<int64_t> expected;
  for (int64_t k = 0; k < 400; ++k) {
    if (!faults->decide(k, bus::sample_identity(command(k))).drop) expected.push_back(k);
  }
  const std::size_t dropped = 400 - expected.size();
  ASSERT_GT(dropped, 70u);
  ASSERT_LT(dropped, 130u);

  Received got;
  Link link(GetParam(), got);
  link.write_steps(400);
  ASSERT_TRUE(eventually([&] { return got.size() >= expected.size(); }, 10s)) << got.size() << " of " << expected.size();
  std::this_thread::sleep_for(200ms);   // reliable: anything not dropped would have arrived by now

  std::vector<int64_t> steps;
  {
    std::lock_guard lock(got.mutex);
    for (const auto& s : got.samples) steps.push_back(s.header.step);
  }
  // The same samples on every vendor and every run: the decision depends on step and identity only.
  EXPECT_EQ(steps, expected);
  EXPECT_EQ(counters(), (bus::FaultCounters{dropped, 0, 0}));
}

TEST_P(BusFaults, WithoutAPlanForTheTopicSamplesArriveUntouched) {
  for (const char* plan : {"", "corrupt:state@0+100;drop:allocation@0+100=1;kill:agent-1@0"}) {
    SCOPED_TRACE(std::string("plan '") + plan + "'");
    if (*plan) {
      install(plan);
    } else {
      bus::clear_fault_plan();
    }
    bus::reset_fault_counters();
    Received got;
    {
      Link link(GetParam(), got);
      link.write_steps(50);
      ASSERT_TRUE(eventually([&] { return got.size() == 50; }, 10s)) << got.size() << " of 50 samples";
    }
    for (int64_t k = 0; k < 50; ++k) EXPECT_EQ(got.samples[static_cast<std::size_t>(k)], command(k));
    EXPECT_EQ(bus::fault_counters(), (bus::FaultCounters{}));
  }
}

TEST_P(BusFaults, DestroyingADelayedReaderDiscardsPendingSamples) {
  install("delay:rotor_cmd@0=5000");
  Received got;
  Link link(GetParam(), got);
  link.write_steps(5);
  ASSERT_TRUE(eventually([&] { return counters().delayed == 5; }, 10s)) << counters().delayed << " of 5 held";
  const auto t0 = Clock::now();
  link.reader.reset();
  EXPECT_LT(Clock::now() - t0, 2s) << "the reader's destructor waited for the delay";
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(got.size(), 0u);
}

INSTANTIATE_TEST_SUITE_P(Vendors, BusFaults, ::testing::Values(bus::Vendor::fastdds, bus::Vendor::cyclonedds),
                         [](const auto& info) { return std::string(bus::to_string(info.param)); });
