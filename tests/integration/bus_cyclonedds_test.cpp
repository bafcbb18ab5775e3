// Integration tests of the Cyclone DDS bus backend: real Cyclone participants (loopback-only
// profile), in this process and across processes (tests/integration/tools/bus_peer), and
// across vendors when the Fast DDS backend is built.
#include <gtest/gtest.h>

#include "peer.hpp"
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <type_traits>
#include <vector>

#include "tandem/record/cdr.hpp"
#include "tandem/bus/bus.hpp"
#include "test_keystore.hpp"
#include "tandem/msg/messages.hpp"

namespace bus = tandem::bus;
namespace msg = tandem::msg;
using namespace std::chrono_literals;

namespace {

using tandem::test::Peer;

// CTest gives every test executable its own TANDEM_DOMAIN_ID; a manual run gets a fixed one.
// Peer processes inherit it.
const int kDomain = [] {
  setenv("TANDEM_DOMAIN_ID", "101", /*overwrite=*/0);
  return bus::resolve_domain_id();
}();

const std::string kBinDir = TANDEM_TEST_BIN_DIR;

bus::ParticipantConfig config(const std::string& name) {
  bus::ParticipantConfig c;
  c.domain_id = kDomain;
  c.name = name;
  return c;
}

bus::Participant participant(const std::string& name) {
  return bus::Participant::create(bus::Vendor::cyclonedds, config(name));
}

bus::Qos reliable(int depth = 1) {
  bus::Qos q;
  q.reliability = bus::Reliability::reliable;
  q.history_depth = depth;
  return q;
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

// Fills every field of a message with a distinct, non-default value (strings included), in
// IDL order, through the generated visit(): no per-type code, so a new field is covered too.
struct Filler {
  int n = 1;
  int bools = 0;
  template <class T>
  void operator()(const char*, T& value) {
    fill(value);
  }
  void fill(bool& b) { b = (bools++ % 2) == 0; }
  void fill(std::string& s) { s = "value " + std::to_string(n++) + " / \xc3\xbc / with spaces"; }
  template <class T, std::size_t N>
  void fill(std::array<T, N>& a) {
    for (auto& x : a) fill(x);
  }
  template <class T>
    requires std::is_floating_point_v<T>
  void fill(T& v) {
    v = static_cast<T>(n++) * T(1.25) + T(0.001);
  }
  template <class T>
    requires(std::is_integral_v<T> && !std::is_same_v<T, bool>)
  void fill(T& v) {
    const int k = n++;
    if constexpr (sizeof(T) == 1) {
      v = static_cast<T>(k % 100 + 1);
    } else if constexpr (std::is_signed_v<T>) {
      v = static_cast<T>(-(static_cast<int64_t>(k) * 1000003));
    } else {
      v = static_cast<T>(static_cast<uint64_t>(k) * 1000003u + (sizeof(T) == 8 ? (uint64_t{1} << 40) : 0));
    }
  }
  template <class T>
    requires requires(T& t, Filler& f) { t.visit(f); }
  void fill(T& s) {
    s.visit(*this);
  }
};

template <class T>
T filled(int start) {
  T sample;
  Filler f;
  f.n = start;
  f.fill(sample);
  return sample;
}

// ---------------------------------------------------------------------------------------------
// A child process (bus_peer) with its stdin and stdout on pipes. Closing stdin (or destroying
// this object) makes the peer exit.


std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string bus_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const bus::BusError& e) {
    return e.what();
  }
  return "<no BusError thrown>";
}

const char* kLoopbackXml = R"(<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>)";

std::string temp_file(const std::string& name, const std::string& content) {
  const auto path = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(getpid()) + ".xml");
  std::ofstream(path) << content;
  return path.string();
}

// Ping-pong `count` PlantState samples through an echo peer of `vendor`, from a cyclonedds
// participant built from `cfg`: every pong must equal its ping, in order.
void ping_pong_through_echo(const std::string& vendor, const std::string& tag, int count,
                            const bus::ParticipantConfig& cfg) {
  const std::string ping = "test/" + tag + "/ping", pong = "test/" + tag + "/pong";
  Peer peer({"--dds", vendor, "--mode", "echo", "--in", ping, "--out", pong, "--name", "echo-" + vendor});
  auto p = bus::Participant::create(bus::Vendor::cyclonedds, cfg);
  auto writer = p.writer<msg::PlantState>(ping, reliable(100));
  auto reader = p.reader<msg::PlantState>(pong, reliable(100));
  ASSERT_TRUE(peer.wait_for_line("ready", 15s)) << "the " << vendor << " echo peer never matched";
  ASSERT_TRUE(writer.wait_for_readers(1, 10s));
  ASSERT_TRUE(reader.wait_for_writers(1, 10s));

  // Warm-up until the first echo comes back: both directions are then fully discovered.
  msg::PlantState got;
  bool echoed = false;
  for (int i = 0; i < 50 && !echoed; ++i) {
    msg::PlantState warm;
    warm.header.step = -1;
    writer.write(warm);
    if (reader.wait(100ms)) {
      while (reader.take(got)) echoed = echoed || got.header.step == -1;
    }
  }
  ASSERT_TRUE(echoed) << "no echo from the " << vendor << " peer";
  std::this_thread::sleep_for(50ms);
  while (reader.take(got)) {
  }

  std::vector<msg::PlantState> sent;
  for (int i = 1; i <= count; ++i) {
    auto s = filled<msg::PlantState>(i * 100);
    s.header.seq = static_cast<uint64_t>(i);
    s.on_ground = (i % 3) == 0;
    sent.push_back(s);
    writer.write(s);
  }
  std::vector<msg::PlantState> received;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (static_cast<int>(received.size()) < count && std::chrono::steady_clock::now() < end) {
    if (!reader.wait(200ms)) continue;
    while (reader.take(got)) received.push_back(got);
  }
  ASSERT_EQ(received.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    ASSERT_EQ(received[i], sent[i]) << "pong " << i << " differs from its ping (order or content)";
  }
  EXPECT_EQ(peer.stop(), 0) << "the echo peer did not exit cleanly on stdin EOF";
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST(BusCyclone, BackendIdentity) {
  auto p = participant("identity");
  EXPECT_EQ(p.vendor(), bus::Vendor::cyclonedds);
  EXPECT_EQ(p.library_version(), "Cyclone DDS 0.10.2");
  EXPECT_FALSE(p.security_active());
}

TEST(BusCyclone, ProcessMapsCycloneOnly) {
  auto p = participant("maps");
  const std::string maps = read_file("/proc/self/maps");
  EXPECT_NE(maps.find("libddsc"), std::string::npos);
  EXPECT_NE(maps.find("libtandem_bus_cyclonedds.so"), std::string::npos);
  EXPECT_EQ(maps.find("libfastrtps"), std::string::npos);
}

TEST(BusCyclone, EveryMessageTypeRoundTrips) {
  auto p = participant("roundtrip");
  int start = 1;
  std::apply(
      [&](auto... proto) {
        auto one = [&](auto tag) {
          using T = decltype(tag);
          SCOPED_TRACE(T::kTypeName);
          const std::string topic = std::string("test/roundtrip/") + (T::kTypeName + 8);
          auto writer = p.writer<T>(topic, reliable(4));
          auto reader = p.reader<T>(topic, reliable(4));
          ASSERT_TRUE(writer.wait_for_readers(1, 5s));
          const T sent = filled<T>(start);
          start += 1000;
          ASSERT_NE(sent, T{}) << "the filler left the sample at its defaults";
          const int64_t before = now_ns();
          writer.write(sent);
          ASSERT_TRUE(reader.wait(5s));
          T got;
          bus::SampleInfo info;
          ASSERT_TRUE(reader.take(got, &info));
          EXPECT_EQ(got, sent);
          EXPECT_GE(info.source_timestamp_ns, before - 1'000'000);
          EXPECT_GE(info.reception_ns, info.source_timestamp_ns - 1'000'000);
          EXPECT_LE(info.reception_ns, now_ns());
          EXPECT_FALSE(reader.take(got)) << "one write, two samples";
        };
        (one(proto), ...);
      },
      msg::AllMessages{});
}

// The serialized take gives the bytes the middleware carried, undecoded: for every type, the
// vendor's own serialization, which is the XCDR1 of record::encode_cdr padded as the wire has it.
TEST(BusCyclone, TakeSerializedGivesTheWireBytes) {
  auto p = participant("serialized");
  int start = 1;
  std::apply(
      [&](auto... proto) {
        auto one = [&](auto tag) {
          using T = decltype(tag);
          SCOPED_TRACE(T::kTypeName);
          const std::string topic = std::string("test/serialized/") + (T::kTypeName + 8);
          auto writer = p.writer<T>(topic, reliable(4));
          auto reader = p.reader<T>(topic, reliable(4));
          ASSERT_TRUE(writer.wait_for_readers(1, 5s));
          const T sent = filled<T>(start);
          start += 1000;
          writer.write(sent);
          ASSERT_TRUE(reader.wait(5s));
          std::vector<std::uint8_t> bytes;
          bus::SampleInfo info;
          ASSERT_TRUE(reader.take_serialized(bytes, &info));
          // The wire form of encode_cdr's bytes: padded with zeros to a multiple of 4, the pad
          // counted in the encapsulation options' low two bits by Cyclone DDS.
          // A re-encoded sample has neither (the recorder once stored those).
          const std::vector<std::uint8_t> encoded = tandem::record::encode_cdr(sent);
          const std::size_t pad = (4 - encoded.size() % 4) % 4;
          ASSERT_EQ(bytes.size(), encoded.size() + pad);
          EXPECT_EQ(bytes[3], pad) << "encapsulation options";
          std::vector<std::uint8_t> unpadded(bytes.begin(), bytes.begin() + static_cast<long>(encoded.size()));
          unpadded[3] = 0;
          EXPECT_EQ(unpadded, encoded);
          EXPECT_EQ(std::vector<std::uint8_t>(bytes.end() - static_cast<long>(pad), bytes.end()), std::vector<std::uint8_t>(pad, 0));
          EXPECT_GT(info.source_timestamp_ns, 0);
          EXPECT_FALSE(reader.take_serialized(bytes)) << "one write, two samples";
        };
        (one(proto), ...);
      },
      msg::AllMessages{});
}

TEST(BusCyclone, KeyedInstancesAreKeptApart) {
  auto p = participant("keyed");
  auto writer = p.writer<msg::FtRaw>("test/keyed", reliable(1));
  auto reader = p.reader<msg::FtRaw>("test/keyed", reliable(1));
  ASSERT_TRUE(writer.wait_for_readers(1, 5s));
  msg::FtRaw a = filled<msg::FtRaw>(10), b = filled<msg::FtRaw>(20), c = filled<msg::FtRaw>(30);
  a.sensor_id = 1;
  b.sensor_id = 2;
  c.sensor_id = 1;
  writer.write(a);
  writer.write(b);
  writer.write(c);  // replaces a: depth 1 per instance, not per topic
  std::this_thread::sleep_for(200ms);
  std::vector<msg::FtRaw> got;
  msg::FtRaw s;
  while (reader.take(s)) got.push_back(s);
  ASSERT_EQ(got.size(), 2u);
  const auto& one = got[0].sensor_id == 1 ? got[0] : got[1];
  const auto& two = got[0].sensor_id == 2 ? got[0] : got[1];
  EXPECT_EQ(one, c);
  EXPECT_EQ(two, b);
}

TEST(BusCyclone, WaitTimesOutWithoutDataAndWakesOnData) {
  auto p = participant("wait");
  auto writer = p.writer<msg::HumanWrench>("test/wait", reliable());
  auto reader = p.reader<msg::HumanWrench>("test/wait", reliable());
  ASSERT_TRUE(writer.wait_for_readers(1, 5s));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(reader.wait(150ms));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 140ms);

  std::thread later([&] {
    std::this_thread::sleep_for(100ms);
    writer.write(filled<msg::HumanWrench>(5));
  });
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_TRUE(reader.wait(5s));
  EXPECT_LT(std::chrono::steady_clock::now() - t1, 2s);
  later.join();
  msg::HumanWrench got;
  EXPECT_TRUE(reader.take(got));
  EXPECT_EQ(got, filled<msg::HumanWrench>(5));
}

TEST(BusCyclone, MatchedCounts) {
  auto p = participant("matched");
  auto writer = p.writer<msg::WrenchCmd>("test/matched", reliable());
  EXPECT_EQ(writer.status().matched_readers, 0);
  EXPECT_FALSE(writer.wait_for_readers(1, 50ms));
  auto r1 = p.reader<msg::WrenchCmd>("test/matched", reliable());
  {
    auto r2 = p.reader<msg::WrenchCmd>("test/matched", reliable());
    EXPECT_TRUE(writer.wait_for_readers(2, 5s));
    EXPECT_EQ(writer.status().matched_readers, 2);
    EXPECT_TRUE(r2.wait_for_writers(1, 5s));
    EXPECT_EQ(r2.status().matched_writers, 1);
  }
  EXPECT_TRUE(eventually([&] { return writer.status().matched_readers == 1; }, 5000ms));
  EXPECT_EQ(r1.status().matched_writers, 1);
}

TEST(BusCyclone, TwoParticipantsInOneProcessShareTheDomain) {
  auto a = participant("first");
  auto b = participant("second");
  auto writer = a.writer<msg::RotorCmd>("test/two", reliable());
  auto reader = b.reader<msg::RotorCmd>("test/two", reliable());
  ASSERT_TRUE(writer.wait_for_readers(1, 5s));
  const auto sent = filled<msg::RotorCmd>(3);
  writer.write(sent);
  ASSERT_TRUE(reader.wait(5s));
  msg::RotorCmd got;
  ASSERT_TRUE(reader.take(got));
  EXPECT_EQ(got, sent);
}

TEST(BusCyclone, TransientLocalLateJoinerGetsTheLastSample) {
  auto p = participant("late");
  bus::Qos q = reliable(1);
  q.durability = bus::Durability::transient_local;
  auto writer = p.writer<msg::Reference>("test/late", q);
  for (int i = 1; i <= 3; ++i) {
    auto s = filled<msg::Reference>(i);
    s.header.seq = static_cast<uint64_t>(i);
    writer.write(s);
  }
  auto reader = p.reader<msg::Reference>("test/late", q);
  ASSERT_TRUE(reader.wait(5s));
  msg::Reference got;
  ASSERT_TRUE(reader.take(got));
  EXPECT_EQ(got.header.seq, 3u);
  EXPECT_EQ(got.position_m, filled<msg::Reference>(3).position_m);
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(reader.take(got)) << "a depth-1 late joiner got more than the last sample";

  // A volatile late joiner gets nothing of the past.
  auto volatile_reader = p.reader<msg::Reference>("test/late", reliable(1));
  EXPECT_FALSE(volatile_reader.wait(200ms));
}

TEST(BusCyclone, DeadlineMissedIsCountedWhenTheWriterStops) {
  auto p = participant("deadline");
  bus::Qos q = reliable(1);
  q.deadline = 100ms;
  auto writer = p.writer<msg::PlantState>("test/deadline", q);
  auto reader = p.reader<msg::PlantState>("test/deadline", q);
  ASSERT_TRUE(writer.wait_for_readers(1, 5s));
  msg::PlantState s;
  for (int i = 0; i < 20; ++i) {
    s.header.seq = static_cast<uint64_t>(i + 1);
    writer.write(s);
    std::this_thread::sleep_for(10ms);
  }
  msg::PlantState got;
  while (reader.take(got)) {
  }
  const auto before_reader = reader.status().deadline_missed;
  const auto before_writer = writer.status().deadline_missed;
  std::this_thread::sleep_for(650ms);  // about six deadline periods without a sample
  const auto r = reader.status();
  EXPECT_GE(r.deadline_missed, before_reader + 3);
  EXPECT_GE(writer.status().deadline_missed, before_writer + 3);
  // Reading the status does not reset the totals.
  EXPECT_GE(reader.status().deadline_missed, r.deadline_missed);
}

TEST(BusCyclone, LivelinessLostWhenTheWriterIsDestroyed) {
  auto p = participant("liveliness");
  bus::Qos q = reliable(1);
  q.liveliness_lease = 300ms;
  auto reader = p.reader<msg::Heartbeat>("test/liveliness", q);
  {
    auto writer = p.writer<msg::Heartbeat>("test/liveliness", q);
    ASSERT_TRUE(writer.wait_for_readers(1, 5s));
    writer.write(filled<msg::Heartbeat>(1));
    ASSERT_TRUE(eventually([&] { return reader.status().alive_writers == 1; }, 5000ms));
    EXPECT_EQ(reader.status().liveliness_changes, 0u);
  }
  EXPECT_TRUE(eventually([&] { return reader.status().alive_writers == 0; }, 5000ms));
  EXPECT_EQ(reader.status().liveliness_changes, 1u);
  EXPECT_EQ(reader.status().liveliness_changes, 1u) << "reading the status changed the total";
}

TEST(BusCyclone, LivelinessLostWhenAPeerProcessIsKilled) {
  Peer pub({"--dds", "cyclonedds", "--mode", "pub", "--topic", "test/killed", "--lease-ms", "300", "--period-ms",
            "20", "--name", "killed-pub"});
  auto p = participant("liveliness-kill");
  bus::Qos q = reliable(1);
  q.liveliness_lease = 300ms;
  auto reader = p.reader<msg::PlantState>("test/killed", q);
  ASSERT_TRUE(pub.wait_for_line("ready", 15s));
  ASSERT_TRUE(eventually([&] { return reader.status().alive_writers == 1; }, 5000ms));
  pub.kill_hard();
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(eventually([&] { return reader.status().liveliness_changes >= 1; }, 5000ms));
  const auto detected = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(reader.status().alive_writers, 0);
  EXPECT_LT(detected, 3s) << "lease of 300 ms, detection took far longer";
}

TEST(BusCyclone, OnSampleRunsOnTheMiddlewareThread) {
  Peer pub({"--dds", "cyclonedds", "--mode", "pub", "--topic", "test/onsample", "--period-ms", "5", "--name",
            "onsample-pub"});
  auto p = participant("onsample");
  auto reader = p.reader<msg::PlantState>("test/onsample", reliable(10));
  std::mutex m;
  std::vector<uint64_t> seqs;
  std::set<std::thread::id> threads;
  std::atomic<bool> bad_info{false};
  reader.on_sample([&](const msg::PlantState& s, const bus::SampleInfo& info) {
    if (info.source_timestamp_ns <= 0 || info.reception_ns <= 0) bad_info = true;
    std::lock_guard lock(m);
    seqs.push_back(s.header.seq);
    threads.insert(std::this_thread::get_id());
  });
  ASSERT_TRUE(pub.wait_for_line("ready", 15s));
  ASSERT_TRUE(eventually(
      [&] {
        std::lock_guard lock(m);
        return seqs.size() >= 30;
      },
      10000ms));
  pub.stop();
  std::lock_guard lock(m);
  EXPECT_EQ(threads.count(std::this_thread::get_id()), 0u) << "callback ran on the test's thread";
  EXPECT_FALSE(bad_info);
  for (std::size_t i = 1; i < seqs.size(); ++i) EXPECT_LT(seqs[i - 1], seqs[i]) << "out of order at " << i;
}

TEST(BusCyclone, OnSampleDeliversInProcessSamples) {
  auto p = participant("onsample-local");
  auto writer = p.writer<msg::Allocation>("test/onsample_local", reliable(10));
  auto reader = p.reader<msg::Allocation>("test/onsample_local", reliable(10));
  std::vector<msg::Allocation> sent;
  for (int i = 1; i <= 5; ++i) {
    sent.push_back(filled<msg::Allocation>(i * 50));
    sent.back().uav_id = static_cast<uint8_t>(i);
  }
  std::atomic<int> count{0};
  std::atomic<int> mismatches{0};
  std::atomic<int> on_writer_thread{0};
  const auto test_thread = std::this_thread::get_id();
  reader.on_sample([&](const msg::Allocation& s, const bus::SampleInfo&) {
    if (s.uav_id < 1 || s.uav_id > 5 || !(s == sent[s.uav_id - 1])) ++mismatches;
    if (std::this_thread::get_id() == test_thread) ++on_writer_thread;
    ++count;
  });
  EXPECT_THROW(reader.raw()->set_on_data([] {}), bus::BusError) << "a second callback was accepted";
  ASSERT_TRUE(writer.wait_for_readers(1, 5s));
  for (const auto& s : sent) writer.write(s);
  EXPECT_TRUE(eventually([&] { return count == 5; }, 5000ms));
  EXPECT_EQ(count, 5);
  EXPECT_EQ(mismatches, 0);
  // Cyclone delivers to readers in the same process synchronously inside dds_write, so the
  // callback runs on the writing thread (docs/bus-cyclonedds.md): a writer must not hold a lock
  // that its own process's callbacks take.
  EXPECT_EQ(on_writer_thread, 5);
}

TEST(BusCyclone, ProfileErrorsAreBusErrors) {
  auto missing = config("missing-profile");
  missing.profile_file = "/nonexistent/tandem/cyclone.xml";
  const auto e1 = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, missing); });
  EXPECT_NE(e1.find("/nonexistent/tandem/cyclone.xml"), std::string::npos) << e1;
  EXPECT_NE(e1.find("profile_file"), std::string::npos) << e1;

  auto unknown = config("unknown-profile");
  unknown.network_profile = "wan";
  const auto e2 = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, unknown); });
  EXPECT_NE(e2.find("'wan'"), std::string::npos) << e2;
  EXPECT_NE(e2.find("localhost or lan"), std::string::npos) << e2;

  auto rejected = config("rejected-profile");
  rejected.profile_file = temp_file("tandem-bad", "<CycloneDDS><Domain id=\"any\"><General>"
                                                  "<NoSuchSetting>1</NoSuchSetting></General></Domain></CycloneDDS>");
  const auto e3 = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, rejected); });
  std::filesystem::remove(rejected.profile_file);
  EXPECT_NE(e3.find("rejected"), std::string::npos) << e3;
  EXPECT_NE(e3.find(rejected.profile_file), std::string::npos) << e3;

  auto other_domain = config("other-domain-profile");
  other_domain.profile_file = temp_file("tandem-otherdomain", "<CycloneDDS><Domain id=\"233\"></Domain></CycloneDDS>");
  const auto e4 = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, other_domain); });
  std::filesystem::remove(other_domain.profile_file);
  EXPECT_NE(e4.find("233"), std::string::npos) << e4;

  // A participant lease (hot standby) and a file that sets the lease itself: which one holds
  // is not for the backend to guess.
  auto two_leases = config("two-leases");
  two_leases.participant_lease_ms = 150;
  two_leases.profile_file = temp_file("tandem-lease", "<CycloneDDS><Domain id=\"any\"><Discovery>"
                                                      "<LeaseDuration>5s</LeaseDuration></Discovery></Domain></CycloneDDS>");
  const auto lease_error = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, two_leases); });
  std::filesystem::remove(two_leases.profile_file);
  EXPECT_NE(lease_error.find("LeaseDuration"), std::string::npos) << lease_error;
  EXPECT_NE(lease_error.find("150 ms"), std::string::npos) << lease_error;
  EXPECT_NE(lease_error.find(two_leases.profile_file), std::string::npos) << lease_error;

  auto negative_lease = config("negative-lease");
  negative_lease.participant_lease_ms = -1;
  const auto negative_error = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, negative_lease); });
  EXPECT_NE(negative_error.find("participant_lease_ms -1"), std::string::npos) << negative_error;

  auto secure = config("secure");
  secure.security_dir = "/tmp/no-such-tandem-enclave";
  const auto e5 = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, secure); });
  EXPECT_NE(e5.find("/tmp/no-such-tandem-enclave/identity_ca.cert.pem is missing"), std::string::npos) << e5;

  auto bad_peer = config("bad-peer");
  bad_peer.network_profile = "lan";
  bad_peer.lan_peers = {"127.0.0.1\"/><Peer address=\"10.0.0.1"};
  const auto e6 = bus_error_of([&] { bus::Participant::create(bus::Vendor::cyclonedds, bad_peer); });
  EXPECT_NE(e6.find("lan_peers"), std::string::npos) << e6;

  auto named = participant("bad-topic");
  const auto e8 = bus_error_of([&] { named.writer<msg::PlantState>("test/bad-name", reliable()); });
  EXPECT_NE(e8.find("'test/bad-name'"), std::string::npos) << e8;

  bus::Qos bad_depth;
  bad_depth.history_depth = 0;
  auto p = participant("bad-qos");
  const auto e7 = bus_error_of([&] { p.writer<msg::PlantState>("test/badqos", bad_depth); });
  EXPECT_NE(e7.find("history_depth"), std::string::npos) << e7;
}

TEST(BusCyclone, ProfileFileIsUsed) {
  auto c = config("profile-file");
  c.profile_file = temp_file("tandem-loopback", kLoopbackXml);
  auto p = bus::Participant::create(bus::Vendor::cyclonedds, c);
  std::filesystem::remove(c.profile_file);
  auto writer = p.writer<msg::PlantState>("test/profile", reliable());
  auto reader = p.reader<msg::PlantState>("test/profile", reliable());
  ASSERT_TRUE(writer.wait_for_readers(1, 5s));
  writer.write(filled<msg::PlantState>(7));
  ASSERT_TRUE(reader.wait(5s));
  msg::PlantState got;
  ASSERT_TRUE(reader.take(got));
  EXPECT_EQ(got, filled<msg::PlantState>(7));
}

TEST(BusCyclone, CrossProcessPingPong) {
  ping_pong_through_echo("cyclonedds", "xproc", 100, config("pinger"));
}

// The LAN template with loopback values stays on this machine; it must still talk to a peer
// on the localhost profile.
TEST(BusCyclone, LanProfileOnLoopbackTalksToALocalPeer) {
  auto c = config("lan-pinger");
  c.network_profile = "lan";
  c.lan_interface = "127.0.0.1";
  c.lan_peers = {"127.0.0.1"};
  ping_pong_through_echo("cyclonedds", "lan", 10, c);
}

TEST(BusCyclone, CrossVendorPingPongWithFastDds) {
  const auto plugin = std::filesystem::path(kBinDir) / ".." / "lib" / "libtandem_bus_fastdds.so";
  if (!std::filesystem::exists(plugin)) {
    GTEST_SKIP() << "the Fast DDS backend is not built (" << plugin.string() << "): no cross-vendor test";
  }
  ping_pong_through_echo("fastdds", "xvendor", 100, config("pinger-xvendor"));
}

// Security really is on in the participant (asked of the participant, not of the
// configuration), off without it, and the grant is enforced on this participant's endpoints.
TEST(BusCyclone, SecurityIsActiveAndTheGrantIsEnforced) {
  {
    auto c = config("bus-secure");
    c.security_dir = tandem::test::test_keystore() + "/enclaves/bus-secure";
    auto p = bus::Participant::create(bus::Vendor::cyclonedds, c);
    EXPECT_TRUE(p.security_active());
    auto granted = p.writer<msg::Heartbeat>("test/secure", reliable());
    EXPECT_TRUE(static_cast<bool>(granted));
    const auto e = bus_error_of([&] { p.writer<msg::Heartbeat>("test/not_granted", reliable()); });
    EXPECT_NE(e.find("permissions.xml"), std::string::npos) << e;
  }
  EXPECT_FALSE(participant("plain").security_active());
}
