// The bus's contract, one suite for both vendors: every case of BusContract runs on Fast DDS and
// on Cyclone DDS (a value-parametrised GoogleTest suite over bus::Vendor), through the public
// bus API with real participants on the loopback profile, on $TANDEM_DOMAIN_ID, and with
// bus_peer processes of either vendor. CTest runs the executable once per vendor
// (tests/integration/CMakeLists.txt filters on the parameter), so that each process maps only
// the vendor it tests. Where the vendors may differ, VendorFacts says how, and the test asserts
// each one's; what only one backend has is in FastDdsBackend and CycloneBackend at the end.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <type_traits>
#include <vector>

#include "peer.hpp"
#include "tandem/bus/bus.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/record/cdr.hpp"
#include "test_keystore.hpp"

namespace {

namespace bus = tandem::bus;
namespace msg = tandem::msg;
namespace fs = std::filesystem;
using namespace std::chrono_literals;
using bus::Vendor;
using tandem::test::Peer;

constexpr auto kMatchTimeout = 10s;

// CTest gives every test its own TANDEM_DOMAIN_ID; a manual run gets a fixed one. Peer
// processes inherit it.
const int kDomain = [] {
  setenv("TANDEM_DOMAIN_ID", "101", /*overwrite=*/0);
  return bus::resolve_domain_id();
}();

// ---------------------------------------------------------------------------------------------
// What differs between the vendors, and is part of what the tests assert.

struct VendorFacts {
  const char* name;
  const char* library_version;
  const char* library;          // what /proc/self/maps shows of the vendor
  const char* plugin;           // the Tandem backend plugin
  const char* other_library;    // the other vendor's, which must not be mapped
  // The serialized take's encapsulation options (byte 3) for a payload padded by `pad` bytes:
  // Cyclone DDS counts the pad in the low two bits, Fast DDS 2.9 leaves them 0.
  bool options_count_the_pad;
  // A reader in the same process as the writer: Cyclone DDS delivers inside dds_write, on the
  // writing thread (docs/bus-cyclonedds.md); Fast DDS on its own thread.
  bool in_process_callback_on_writer_thread;
  // A profile file that keeps the participant on the loopback interface.
  const char* loopback_profile_xml;
  // What the refusal of a malformed profile file says besides naming it.
  const char* malformed_profile_words;
};

const VendorFacts kFastDds{
    "fastdds", "Fast DDS 2.9.1", "libfastrtps", "libtandem_bus_fastdds.so", "libddsc", false, false,
    R"(<?xml version="1.0"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <transport_descriptors><transport_descriptor>
    <transport_id>test_udp</transport_id><type>UDPv4</type>
    <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    <maxInitialPeersRange>60</maxInitialPeersRange>
  </transport_descriptor></transport_descriptors>
  <participant profile_name="test_file_profile" is_default_profile="true"><rtps>
    <userTransports><transport_id>test_udp</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
    <builtin>
      <initialPeersList><locator><udpv4><address>127.0.0.1</address></udpv4></locator></initialPeersList>
      <metatrafficUnicastLocatorList><locator><udpv4><address>127.0.0.1</address></udpv4></locator></metatrafficUnicastLocatorList>
    </builtin>
  </rtps></participant>
</profiles></dds>)",
    "could not load profile file"};

const VendorFacts kCycloneDds{
    "cyclonedds", "Cyclone DDS 0.10.2", "libddsc", "libtandem_bus_cyclonedds.so", "libfastrtps", true, true,
    R"(<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>)",
    "rejected"};

const VendorFacts& facts(Vendor v) { return v == Vendor::fastdds ? kFastDds : kCycloneDds; }

// ---------------------------------------------------------------------------------------------
// Helpers

bus::ParticipantConfig config(const std::string& name) {
  bus::ParticipantConfig c;
  c.domain_id = kDomain;
  c.name = name;
  return c;
}

bus::Qos reliable(int depth = 1) {
  bus::Qos q;
  q.reliability = bus::Reliability::reliable;
  q.history_depth = depth;
  return q;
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

template <class T>
bool take_within(bus::Reader<T>& reader, T& sample, std::chrono::nanoseconds timeout, bus::SampleInfo* info = nullptr) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (reader.take(sample, info)) return true;
    reader.wait(10ms);
  }
  return reader.take(sample, info);
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Fills every field of a message with a distinct, non-default value (strings with spaces,
// punctuation and UTF-8 included; the upper half of 64-bit integers), in IDL order, through the
// generated visit(): no per-type code, so a new field is covered too.
struct Filler {
  int n = 1;
  int bools = 0;
  template <class T>
  void operator()(const char*, T& value) {
    fill(value);
  }
  void fill(bool& b) { b = (bools++ % 2) == 0; }
  void fill(std::string& s) { s = "value " + std::to_string(n++) + " / \xc3\xbc / with spaces;and=punctuation"; }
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
      v = static_cast<T>(-(static_cast<int64_t>(k) * 1000003 + (sizeof(T) == 8 ? (int64_t{1} << 40) : 0)));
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

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string temp_file(const std::string& name, const std::string& content) {
  const auto path = fs::temp_directory_path() / (name + "-" + std::to_string(getpid()) + ".xml");
  std::ofstream(path) << content;
  return path.string();
}

std::string bus_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const bus::BusError& e) {
    return e.what();
  }
  return "<no BusError thrown>";
}

std::set<std::string> fast_shm_files() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/dev/shm", ec)) {
    const auto name = entry.path().filename().string();
    if (name.rfind("fastrtps_", 0) == 0 || name.rfind("fast_datasharing", 0) == 0) out.insert(name);
  }
  return out;
}

bool plugin_built(Vendor v) { return fs::exists(fs::path(TANDEM_TEST_BIN_DIR) / ".." / "lib" / facts(v).plugin); }

// ---------------------------------------------------------------------------------------------

// Every case checks that it left no Fast DDS shared memory behind and that the process maps
// none: the loopback profile is UDP only, on both vendors.
class BusContract : public ::testing::TestWithParam<Vendor> {
 protected:
  void SetUp() override { shm_before_ = fast_shm_files(); }
  void TearDown() override {
    for (const auto& name : fast_shm_files()) {
      EXPECT_TRUE(shm_before_.count(name)) << "/dev/shm/" << name << " appeared during the test";
    }
    EXPECT_EQ(read_file("/proc/self/maps").find("/dev/shm/"), std::string::npos) << "the process maps shared memory";
  }
  Vendor vendor() const { return GetParam(); }
  const VendorFacts& fact() const { return facts(GetParam()); }
  bus::Participant participant(const std::string& name) const { return bus::Participant::create(vendor(), config(name)); }
  bus::Participant participant(const bus::ParticipantConfig& c) const { return bus::Participant::create(vendor(), c); }
  std::string error_of(const bus::ParticipantConfig& c) const {
    return bus_error_of([&] { bus::Participant::create(vendor(), c); });
  }

  // Ping-pong `count` PlantState samples through an echo peer of `peer_vendor`, from a
  // participant of this vendor built from `cfg`: every pong must equal its ping, in order.
  void ping_pong_through_echo(Vendor peer_vendor, const std::string& tag, int count, const bus::ParticipantConfig& cfg) {
    const std::string peer_name = facts(peer_vendor).name;
    const std::string ping = "test/" + tag + "/ping", pong = "test/" + tag + "/pong";
    Peer peer({"--dds", peer_name, "--mode", "echo", "--in", ping, "--out", pong, "--name", "echo-" + peer_name});
    auto p = participant(cfg);
    auto writer = p.writer<msg::PlantState>(ping, reliable(100));
    auto reader = p.reader<msg::PlantState>(pong, reliable(100));
    ASSERT_TRUE(peer.wait_for_line("ready", 30s)) << "the " << peer_name << " echo peer never matched: " << peer.output();
    ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
    ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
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
    ASSERT_TRUE(echoed) << "no echo from the " << peer_name << " peer";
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

 private:
  std::set<std::string> shm_before_;
};

// ---------------------------------------------------------------------------------------------
// The backend

TEST_P(BusContract, BackendIdentity) {
  auto p = participant("identity");
  EXPECT_EQ(p.vendor(), vendor());
  EXPECT_EQ(p.library_version(), fact().library_version);
  EXPECT_FALSE(p.security_active());
}

TEST_P(BusContract, ProcessMapsItsVendorAndNotTheOther) {
  auto p = participant("maps");
  const std::string maps = read_file("/proc/self/maps");
  EXPECT_NE(maps.find(fact().library), std::string::npos);
  EXPECT_NE(maps.find(fact().plugin), std::string::npos);
  EXPECT_EQ(maps.find(fact().other_library), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Samples

template <class T>
void round_trip(bus::Participant& pub, bus::Participant& sub, int start) {
  SCOPED_TRACE(T::kTypeName);
  const std::string topic = std::string("test/roundtrip/") + (T::kTypeName + 8);
  auto reader = sub.reader<T>(topic, reliable(4));
  auto writer = pub.writer<T>(topic, reliable(4));
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
  const T sent = filled<T>(start);
  ASSERT_NE(sent, T{}) << "the filler left the sample at its defaults";
  const int64_t before = now_ns();
  writer.write(sent);
  T received{};
  bus::SampleInfo info;
  ASSERT_TRUE(take_within(reader, received, 5s, &info));
  EXPECT_EQ(received, sent);
  // Field by field as well, so that a failure names the field.
  int fields = 0;
  received.visit([&](const char* name, const auto& field) {
    bool same = false;
    sent.visit([&](const char* other, const auto& want) {
      if constexpr (std::is_same_v<std::decay_t<decltype(field)>, std::decay_t<decltype(want)>>) {
        if (std::string(name) == other) same = field == want;
      }
    });
    EXPECT_TRUE(same) << "field " << name;
    ++fields;
  });
  EXPECT_GT(fields, 1);
  EXPECT_GE(info.source_timestamp_ns, before - 1'000'000);
  EXPECT_LE(info.source_timestamp_ns, before + 5'000'000'000);
  EXPECT_GE(info.reception_ns, info.source_timestamp_ns - 1'000'000);
  EXPECT_LE(info.reception_ns, now_ns());
  EXPECT_FALSE(reader.take(received)) << "exactly one sample was written";
}

TEST_P(BusContract, EveryMessageTypeRoundTripsWithEveryField) {
  auto pub = participant("roundtrip-pub");
  auto sub = participant("roundtrip-sub");
  int start = 1;
  std::apply([&](auto... types) { ((round_trip<decltype(types)>(pub, sub, start), start += 1000), ...); },
             msg::AllMessages{});
}

// The serialized take gives the bytes the middleware carried, undecoded: for every type, the
// vendor's own serialization, which is the XCDR1 of record::encode_cdr padded as the wire has it.
TEST_P(BusContract, TakeSerializedGivesTheWireBytes) {
  auto pub = participant("serialized-pub");
  auto sub = participant("serialized-sub");
  int start = 1;
  std::apply(
      [&](auto... proto) {
        auto one = [&](auto tag) {
          using T = decltype(tag);
          SCOPED_TRACE(T::kTypeName);
          const std::string topic = std::string("test/serialized/") + (T::kTypeName + 8);
          auto reader = sub.reader<T>(topic, reliable(4));
          auto writer = pub.writer<T>(topic, reliable(4));
          ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
          ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
          const T sent = filled<T>(start);
          start += 1000;
          writer.write(sent);
          ASSERT_TRUE(reader.wait(5s));
          std::vector<std::uint8_t> bytes;
          bus::SampleInfo info;
          ASSERT_TRUE(reader.take_serialized(bytes, &info));
          // The wire form of encode_cdr's bytes: padded with zeros to a multiple of 4. A
          // re-encoded sample has no pad (the recorder once stored those).
          const std::vector<std::uint8_t> encoded = tandem::record::encode_cdr(sent);
          const std::size_t pad = (4 - encoded.size() % 4) % 4;
          ASSERT_EQ(bytes.size(), encoded.size() + pad);
          EXPECT_EQ(bytes[3], fact().options_count_the_pad ? pad : 0) << "encapsulation options";
          std::vector<std::uint8_t> unpadded(bytes.begin(), bytes.begin() + static_cast<long>(encoded.size()));
          unpadded[3] = 0;
          EXPECT_EQ(unpadded, encoded);
          EXPECT_EQ(std::vector<std::uint8_t>(bytes.end() - static_cast<long>(pad), bytes.end()),
                    std::vector<std::uint8_t>(pad, 0));
          EXPECT_GT(info.source_timestamp_ns, 0);
          EXPECT_FALSE(reader.take_serialized(bytes)) << "exactly one sample was written";
          // The typed take still decodes afterwards.
          writer.write(sent);
          T again{};
          ASSERT_TRUE(take_within(reader, again, 5s));
          EXPECT_EQ(again, sent);
        };
        (one(proto), ...);
      },
      msg::AllMessages{});
}

TEST_P(BusContract, KeyedTopicKeepsInstancesApart) {
  auto pub = participant("keyed-pub");
  auto sub = participant("keyed-sub");
  auto reader = sub.reader<msg::Allocation>("test/keyed", reliable(1));   // depth 1 per instance
  auto writer = pub.writer<msg::Allocation>("test/keyed", reliable(1));
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
  msg::Allocation a = filled<msg::Allocation>(7);
  for (auto [uav, thrust] : {std::pair{1, 10.0}, {2, 20.0}, {1, 11.0}, {3, 30.0}, {2, 21.0}}) {
    a.uav_id = static_cast<uint8_t>(uav);
    a.thrust_n = thrust;
    writer.write(a);
  }
  std::this_thread::sleep_for(300ms);
  std::map<int, double> latest;
  msg::Allocation got;
  while (reader.take(got)) {
    EXPECT_FALSE(latest.count(got.uav_id)) << "two samples kept for uav " << int(got.uav_id);
    latest[got.uav_id] = got.thrust_n;
    EXPECT_EQ(got.moment_nm, a.moment_nm);
  }
  // The last sample of each UAV, none lost to another UAV's sample.
  EXPECT_EQ(latest, (std::map<int, double>{{1, 11.0}, {2, 21.0}, {3, 30.0}}));
}

TEST_P(BusContract, WaitTimesOutWithoutDataAndWakesOnData) {
  auto pub = participant("wait-pub");
  auto sub = participant("wait-sub");
  auto reader = sub.reader<msg::HumanWrench>("test/wait", reliable());
  auto writer = pub.writer<msg::HumanWrench>("test/wait", reliable());
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(reader.wait(200ms));
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_GE(waited, 180ms);
  EXPECT_LT(waited, 2s);

  std::thread later([&] {
    std::this_thread::sleep_for(50ms);
    writer.write(filled<msg::HumanWrench>(5));
  });
  start = std::chrono::steady_clock::now();
  EXPECT_TRUE(reader.wait(5s));
  EXPECT_LT(std::chrono::steady_clock::now() - start, 3s) << "wait() returned late";
  later.join();
  msg::HumanWrench got;
  ASSERT_TRUE(reader.take(got));
  EXPECT_EQ(got, filled<msg::HumanWrench>(5));
  EXPECT_FALSE(reader.wait(50ms)) << "nothing left unread";
}

// From another process, the callback runs on a middleware thread, every sample in order.
TEST_P(BusContract, OnSampleFromAnotherProcessRunsOnAMiddlewareThreadInOrder) {
  Peer pub({"--dds", fact().name, "--mode", "pub", "--topic", "test/onsample", "--period-ms", "5", "--name",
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
  ASSERT_TRUE(pub.wait_for_line("ready", 30s)) << pub.output();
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

// In the same process: every sample, once, and on the thread VendorFacts says; a second
// callback is refused.
TEST_P(BusContract, OnSampleDeliversEveryInProcessSample) {
  auto pub = participant("onsample-local-pub");
  auto sub = participant("onsample-local-sub");
  auto reader = sub.reader<msg::HumanWrench>("test/onsample_local", reliable(32));
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<uint64_t> seqs;
  std::atomic<int> on_writer_thread{0}, mismatches{0};
  const auto test_thread = std::this_thread::get_id();
  reader.on_sample([&](const msg::HumanWrench& s, const bus::SampleInfo& info) {
    if (info.source_timestamp_ns <= 0 || s.force_n[2] != static_cast<double>(s.header.seq) * 2) ++mismatches;
    if (std::this_thread::get_id() == test_thread) ++on_writer_thread;
    std::lock_guard lock(mutex);
    seqs.push_back(s.header.seq);
    cv.notify_all();
  });
  EXPECT_NE(bus_error_of([&] { reader.raw()->set_on_data([] {}); }).find("set_on_data called twice"), std::string::npos)
      << "a second callback was accepted";
  auto writer = pub.writer<msg::HumanWrench>("test/onsample_local", reliable(32));
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  for (uint64_t i = 1; i <= 20; ++i) {
    msg::HumanWrench s;
    s.header.seq = i;
    s.force_n[2] = static_cast<double>(i) * 2;
    writer.write(s);
  }
  std::unique_lock lock(mutex);
  ASSERT_TRUE(cv.wait_for(lock, 5s, [&] { return seqs.size() >= 20; })) << seqs.size() << " of 20";
  std::vector<uint64_t> want(20);
  for (uint64_t i = 0; i < 20; ++i) want[i] = i + 1;
  EXPECT_EQ(seqs, want);
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(on_writer_thread, fact().in_process_callback_on_writer_thread ? 20 : 0);
}

// ---------------------------------------------------------------------------------------------
// Matching, durability, deadline, liveliness

TEST_P(BusContract, MatchedCountsFollowReadersAndWriters) {
  auto pub = participant("match-pub");
  auto sub = participant("match-sub");
  auto writer = pub.writer<msg::PlantState>("test/match", reliable());
  EXPECT_EQ(writer.status().matched_readers, 0);
  EXPECT_FALSE(writer.wait_for_readers(1, 100ms));
  auto r1 = sub.reader<msg::PlantState>("test/match", reliable());
  {
    auto r2 = sub.reader<msg::PlantState>("test/match", reliable());
    ASSERT_TRUE(writer.wait_for_readers(2, kMatchTimeout));
    EXPECT_EQ(writer.status().matched_readers, 2);
    ASSERT_TRUE(r2.wait_for_writers(1, kMatchTimeout));
    EXPECT_EQ(r2.status().matched_writers, 1);
  }
  EXPECT_TRUE(eventually([&] { return writer.status().matched_readers == 1; }, 5000ms)) << "a destroyed reader stays matched";
  ASSERT_TRUE(r1.wait_for_writers(1, kMatchTimeout));
  EXPECT_EQ(r1.status().matched_writers, 1);
}

TEST_P(BusContract, TransientLocalLateJoinerGetsTheLastSampleAndAVolatileOneNothing) {
  auto pub = participant("tl-pub");
  bus::Qos q = reliable(1);
  q.durability = bus::Durability::transient_local;
  auto writer = pub.writer<msg::Reference>("test/transient_local", q);
  for (int i = 1; i <= 3; ++i) {
    auto s = filled<msg::Reference>(i);
    s.header.seq = static_cast<uint64_t>(i);
    writer.write(s);
  }
  auto sub = participant("tl-sub");
  auto reader = sub.reader<msg::Reference>("test/transient_local", q);
  ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
  msg::Reference got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  EXPECT_EQ(got.header.seq, 3u);
  EXPECT_EQ(got.position_m, filled<msg::Reference>(3).position_m);
  EXPECT_FALSE(take_within(reader, got, 200ms)) << "depth 1: only the last sample is kept";
  auto volatile_reader = sub.reader<msg::Reference>("test/transient_local", reliable(1));
  ASSERT_TRUE(volatile_reader.wait_for_writers(1, kMatchTimeout));
  EXPECT_FALSE(take_within(volatile_reader, got, 200ms)) << "a volatile late joiner got the past";
}

TEST_P(BusContract, DeadlineMissedIsCountedWhenTheWriterStops) {
  auto pub = participant("deadline-pub");
  auto sub = participant("deadline-sub");
  bus::Qos q = reliable(1);
  q.deadline = 50ms;
  q.liveliness_lease = 300ms;
  auto reader = sub.reader<msg::FtRaw>("test/deadline", q);
  auto writer = pub.writer<msg::FtRaw>("test/deadline", q);
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  msg::FtRaw s;
  s.sensor_id = 1;
  for (int i = 0; i < 10; ++i) {
    writer.write(s);
    std::this_thread::sleep_for(10ms);
  }
  msg::FtRaw got;
  while (reader.take(got)) {
  }
  EXPECT_EQ(reader.status().alive_writers, 1);
  const auto reader_before = reader.status().deadline_missed;
  const auto writer_before = writer.status().deadline_missed;
  std::this_thread::sleep_for(400ms);  // about eight periods without a sample
  const auto rs = reader.status();
  EXPECT_GE(rs.deadline_missed, reader_before + 3) << "reader deadline misses";
  EXPECT_GE(writer.status().deadline_missed, writer_before + 3) << "writer deadline misses";
  EXPECT_EQ(rs.samples_lost, 0u);
  // Totals, not "since the last call".
  EXPECT_GE(reader.status().deadline_missed, rs.deadline_missed);
}

TEST_P(BusContract, AliveWritersFollowTheWriter) {
  auto sub = participant("liveliness-sub");
  bus::Qos q = reliable(1);
  q.liveliness_lease = 300ms;
  auto reader = sub.reader<msg::Heartbeat>("test/liveliness", q);
  {
    auto pub = participant("liveliness-pub");
    auto writer = pub.writer<msg::Heartbeat>("test/liveliness", q);
    ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
    writer.write(filled<msg::Heartbeat>(1));
    msg::Heartbeat got;
    ASSERT_TRUE(take_within(reader, got, 5s));
    EXPECT_TRUE(eventually([&] { return reader.status().alive_writers == 1; }, 2000ms));
  }
  EXPECT_TRUE(eventually([&] { return reader.status().alive_writers == 0; }, 5000ms));
}

// A writer that dies without saying goodbye is seen as not alive once its lease runs out.
TEST_P(BusContract, LivelinessLossIsCountedWhenAWriterProcessIsKilled) {
  Peer peer({"--dds", fact().name, "--mode", "pub", "--topic", "test/killed", "--lease-ms", "300", "--period-ms", "20",
             "--name", "doomed"});
  auto p = participant("liveliness-watcher");
  bus::Qos q;
  q.liveliness_lease = 300ms;
  auto reader = p.reader<msg::PlantState>("test/killed", q);
  ASSERT_TRUE(peer.wait_for_line("ready", 30s)) << "bus_peer said: " << peer.output();
  msg::PlantState got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  // The liveliness status may follow the first sample.
  EXPECT_TRUE(eventually([&] { return reader.status().alive_writers == 1; }, 3000ms));
  EXPECT_EQ(reader.status().liveliness_changes, 0u);
  peer.kill_hard();
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(eventually([&] { return reader.status().liveliness_changes >= 1; }, 5000ms));
  const auto detected = std::chrono::steady_clock::now() - t0;
  const auto s = reader.status();
  EXPECT_EQ(s.liveliness_changes, 1u);
  EXPECT_EQ(s.alive_writers, 0);
  EXPECT_LT(detected, 3s) << "lease of 300 ms, detection took far longer";
}

// ---------------------------------------------------------------------------------------------
// Configuration: refused with the input named

TEST_P(BusContract, UnknownNetworkProfileIsRefused) {
  auto c = config("bad-network");
  c.network_profile = "wifi";
  const auto what = error_of(c);
  EXPECT_NE(what.find("'wifi'"), std::string::npos) << what;
  EXPECT_NE(what.find("localhost or lan"), std::string::npos) << what;
}

TEST_P(BusContract, NegativeParticipantLeaseIsRefused) {
  auto c = config("negative-lease");
  c.participant_lease_ms = -5;
  const auto what = error_of(c);
  EXPECT_NE(what.find("participant_lease_ms -5"), std::string::npos) << what;
}

TEST_P(BusContract, MissingProfileFileIsRefused) {
  auto c = config("missing-profile");
  c.profile_file = "/nonexistent/tandem-profile.xml";
  const auto what = error_of(c);
  EXPECT_NE(what.find("/nonexistent/tandem-profile.xml"), std::string::npos) << what;
}

TEST_P(BusContract, MalformedProfileFileIsRefused) {
  auto c = config("bad-profile");
  c.profile_file = temp_file("tandem-bad-profile", vendor() == Vendor::fastdds
                                                       ? "<dds><profiles><participant profile_name=\"p\" "
                                                         "is_default_profile=\"true\"><rtps></participant></profiles>"
                                                       : "<CycloneDDS><Domain id=\"any\"><General>"
                                                         "<NoSuchSetting>1</NoSuchSetting></General></Domain></CycloneDDS>");
  const auto what = error_of(c);
  fs::remove(c.profile_file);
  EXPECT_NE(what.find(fact().malformed_profile_words), std::string::npos) << what;
  EXPECT_NE(what.find(c.profile_file), std::string::npos) << what;
}

TEST_P(BusContract, LoopbackProfileFileIsUsedAndLoadsTwice) {
  auto c = config("file-profile");
  c.profile_file = temp_file("tandem-file-profile", fact().loopback_profile_xml);
  auto from_file = participant(c);
  auto builtin = participant("builtin-profile");
  auto reader = builtin.reader<msg::WrenchCmd>("test/file_profile", reliable());
  auto writer = from_file.writer<msg::WrenchCmd>("test/file_profile", reliable());
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  const auto w = filled<msg::WrenchCmd>(9);
  writer.write(w);
  msg::WrenchCmd got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  EXPECT_EQ(got, w);
  // A second participant from the same file (Fast DDS refuses to load a profile twice).
  EXPECT_NO_THROW(participant(c));
  fs::remove(c.profile_file);
}

TEST_P(BusContract, LanPeerThatIsNotAnAddressIsRefused) {
  for (const std::string peer : {"not-an-address", "127.0.0.1\"/><Peer address=\"10.0.0.1"}) {
    auto bad = config("lan-bad");
    bad.network_profile = "lan";
    bad.lan_interface = "127.0.0.1";
    bad.lan_peers = {peer};
    const auto what = error_of(bad);
    EXPECT_NE(what.find("lan_peers"), std::string::npos) << what;
    EXPECT_NE(what.find("'" + peer + "'"), std::string::npos) << what;
  }
}

TEST_P(BusContract, IncompleteEnclaveIsRefusedNamingTheFile) {
  auto c = config("secure");
  c.security_dir = "/tmp/no-such-tandem-enclave";
  const std::string e = error_of(c);
  EXPECT_NE(e.find("/tmp/no-such-tandem-enclave/identity_ca.cert.pem is missing"), std::string::npos) << e;
}

TEST_P(BusContract, UnknownTypeBadQosAndBadNamesAreRefused) {
  auto p = participant("bad-entities");
  const auto unknown = bus_error_of([&] { p.raw()->create_writer("test/unknown", "tandem::NoSuchType", bus::Qos{}); });
  EXPECT_NE(unknown.find("tandem::NoSuchType"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("tandem::PlantState"), std::string::npos) << unknown << ": the known types are not named";
  bus::Qos zero_depth;
  zero_depth.history_depth = 0;
  const auto depth_w = bus_error_of([&] { p.writer<msg::PlantState>("test/depth", zero_depth); });
  EXPECT_NE(depth_w.find("history_depth"), std::string::npos) << depth_w;
  const auto depth_r = bus_error_of([&] { p.reader<msg::PlantState>("test/depth", zero_depth); });
  EXPECT_NE(depth_r.find("history_depth"), std::string::npos) << depth_r;
  auto w = p.writer<msg::PlantState>("test/typed", bus::Qos{});
  const auto two_types = bus_error_of([&] { p.reader<msg::WrenchCmd>("test/typed", bus::Qos{}); });
  EXPECT_NE(two_types.find("a topic name carries one type"), std::string::npos) << two_types;
  // A name that one vendor refuses is refused on both (a topic must work across vendors).
  for (const std::string name : {"test/bad-name", "9starts/with_digit", "with space", ""}) {
    const auto e = bus_error_of([&] { p.writer<msg::PlantState>(name, bus::Qos{}); });
    EXPECT_NE(e.find("topic name '" + name + "'"), std::string::npos) << e;
  }
}

// Security really is on in the participant (asked of the participant, not of the
// configuration), off without it, and the grant is enforced on this participant's endpoints.
TEST_P(BusContract, SecurityIsActiveAndTheGrantIsEnforced) {
  {
    auto c = config("bus-secure");
    c.security_dir = tandem::test::test_keystore() + "/enclaves/bus-secure";
    auto p = participant(c);
    EXPECT_TRUE(p.security_active());
    auto granted = p.writer<msg::Heartbeat>("test/secure", reliable());
    EXPECT_TRUE(static_cast<bool>(granted));
    const auto e = bus_error_of([&] { p.writer<msg::Heartbeat>("test/not_granted", reliable()); });
    EXPECT_NE(e.find("permissions.xml"), std::string::npos) << e;
  }
  EXPECT_FALSE(participant("plain").security_active());
}

// ---------------------------------------------------------------------------------------------
// Across processes and vendors, through the bus_peer helper

TEST_P(BusContract, PingPongThroughAPeerOfEachVendor) {
  for (Vendor peer : {Vendor::fastdds, Vendor::cyclonedds}) {
    SCOPED_TRACE(std::string("peer on ") + facts(peer).name);
    if (!plugin_built(peer)) {
      ADD_FAILURE() << facts(peer).plugin << " is not built";
      continue;
    }
    ping_pong_through_echo(peer, std::string("xproc_") + facts(peer).name, 100,
                           config(std::string("pinger-") + facts(peer).name));
  }
}

// The LAN template with loopback values stays on this machine; it must still talk to a peer
// on the localhost profile.
TEST_P(BusContract, LanProfileOnLoopbackTalksToALocalPeer) {
  auto c = config("lan-pinger");
  c.network_profile = "lan";
  c.lan_interface = "127.0.0.1";
  c.lan_peers = {"127.0.0.1"};
  ping_pong_through_echo(vendor(), "lan", 10, c);
}

std::string vendor_name(const ::testing::TestParamInfo<Vendor>& info) { return facts(info.param).name; }

}  // namespace

// How GoogleTest prints the parameter ("fastdds" rather than its bytes).
namespace tandem::bus {
void PrintTo(Vendor v, std::ostream* out) { *out << to_string(v); }
}  // namespace tandem::bus

namespace {

INSTANTIATE_TEST_SUITE_P(Vendors, BusContract, ::testing::Values(Vendor::fastdds, Vendor::cyclonedds), vendor_name);

// ---------------------------------------------------------------------------------------------
// What only one backend has

TEST(FastDdsBackend, ProfileThatIsNotLoopbackOnlyIsRefusedForLocalhost) {
  // Well-formed, but with Fast DDS's built-in transports (every interface, shared memory).
  auto c = config("open-profile");
  c.profile_file = temp_file("tandem-open-profile",
                             "<?xml version=\"1.0\"?><dds xmlns=\"http://www.eprosima.com/XMLSchemas/"
                             "fastRTPS_Profiles\"><profiles><participant profile_name=\"open\" "
                             "is_default_profile=\"true\"><rtps><name>open</name></rtps>"
                             "</participant></profiles></dds>");
  const auto what = bus_error_of([&] { bus::Participant::create(Vendor::fastdds, c); });
  fs::remove(c.profile_file);
  EXPECT_NE(what.find("useBuiltinTransports false"), std::string::npos) << what;
}

TEST(CycloneDdsBackend, ProfileForAnotherDomainIsRefused) {
  auto c = config("other-domain-profile");
  c.profile_file = temp_file("tandem-otherdomain", "<CycloneDDS><Domain id=\"233\"></Domain></CycloneDDS>");
  const auto what = bus_error_of([&] { bus::Participant::create(Vendor::cyclonedds, c); });
  fs::remove(c.profile_file);
  EXPECT_NE(what.find("233"), std::string::npos) << what;
}

// A participant lease (hot standby) and a file that sets the lease itself: which one holds is
// not for the backend to guess.
TEST(CycloneDdsBackend, LeaseInTheProfileAndInTheConfigurationIsRefused) {
  auto c = config("two-leases");
  c.participant_lease_ms = 150;
  c.profile_file = temp_file("tandem-lease", "<CycloneDDS><Domain id=\"any\"><Discovery>"
                                             "<LeaseDuration>5s</LeaseDuration></Discovery></Domain></CycloneDDS>");
  const auto what = bus_error_of([&] { bus::Participant::create(Vendor::cyclonedds, c); });
  fs::remove(c.profile_file);
  EXPECT_NE(what.find("LeaseDuration"), std::string::npos) << what;
  EXPECT_NE(what.find("150 ms"), std::string::npos) << what;
  EXPECT_NE(what.find(c.profile_file), std::string::npos) << what;
}

}  // namespace
