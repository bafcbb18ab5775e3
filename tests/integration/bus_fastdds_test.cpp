// The Fast DDS backend through the public bus API: real participants on the loopback profile,
// on the domain $TANDEM_DOMAIN_ID, and (when the helper exists) a bus_peer process per vendor.
#include <gtest/gtest.h>

#include "peer.hpp"
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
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

namespace {

using tandem::test::Peer;

using namespace std::chrono_literals;
using tandem::bus::BusError;
using tandem::bus::Durability;
using tandem::bus::Participant;
using tandem::bus::ParticipantConfig;
using tandem::bus::Qos;
using tandem::bus::Reliability;
using tandem::bus::Vendor;
namespace msg = tandem::msg;
namespace fs = std::filesystem;

constexpr auto kMatchTimeout = 10s;

ParticipantConfig config(const std::string& name) {
  ParticipantConfig c;
  c.domain_id = tandem::bus::resolve_domain_id(0);
  c.name = name;
  return c;
}

Participant participant(const std::string& name) {
  return Participant::create(Vendor::fastdds, config(name));
}

// Fills every field with a value no other field has (and that is not the default), walking
// nested structs and arrays through the generated visit().
template <class T>
concept Visitable = requires(T& t) { t.visit([](const char*, auto&) {}); };

template <class T>
struct IsArray : std::false_type {};
template <class E, std::size_t N>
struct IsArray<std::array<E, N>> : std::true_type {};

struct Filler {
  int counter = 1;
  template <class T>
  void fill(T& value) {
    if constexpr (Visitable<T>) {
      value.visit([this](const char*, auto& field) { fill(field); });
    } else if constexpr (IsArray<T>::value) {
      for (auto& element : value) fill(element);
    } else if constexpr (std::is_same_v<T, std::string>) {
      value = "text-" + std::to_string(counter++) + " with spaces;and=punctuation";
    } else if constexpr (std::is_same_v<T, bool>) {
      value = (counter++ % 2) == 1;
    } else if constexpr (std::is_floating_point_v<T>) {
      value = static_cast<T>(counter++) + static_cast<T>(0.125);
    } else if constexpr (std::is_integral_v<T> && sizeof(T) == 8) {
      // Exercises the upper half of 64-bit members.
      value = static_cast<T>((int64_t{counter} << 40) + counter);
      ++counter;
    } else {
      value = static_cast<T>(counter++ % 200 + 1);
    }
  }
};

template <class T>
T filled(int start = 1) {
  T value{};
  Filler filler{start};
  filler.fill(value);
  return value;
}

template <class T>
bool take_within(tandem::bus::Reader<T>& reader, T& sample, std::chrono::nanoseconds timeout,
                 tandem::bus::SampleInfo* info = nullptr) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (reader.take(sample, info)) return true;
    reader.wait(10ms);
  }
  return reader.take(sample, info);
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

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Every test checks that it left no Fast DDS shared memory behind and mapped none.
class FastBus : public ::testing::Test {
 protected:
  void SetUp() override { shm_before_ = fast_shm_files(); }
  void TearDown() override {
    for (const auto& name : fast_shm_files()) {
      EXPECT_TRUE(shm_before_.count(name)) << "/dev/shm/" << name << " appeared during the test";
    }
    EXPECT_EQ(read_file("/proc/self/maps").find("/dev/shm/"), std::string::npos)
        << "the process maps shared memory";
  }
  std::set<std::string> shm_before_;
};

// ---------------------------------------------------------------------------------------------

template <class T>
void round_trip(Participant& pub, Participant& sub) {
  SCOPED_TRACE(T::kTypeName);
  const std::string topic = std::string("test/roundtrip/") + T::kTypeName;
  Qos qos;
  qos.history_depth = 4;
  auto reader = sub.reader<T>(topic, qos);
  auto writer = pub.writer<T>(topic, qos);
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));

  const T sent = filled<T>(3);
  ASSERT_NE(sent, T{}) << "the filler left the sample at its defaults";
  const auto before = std::chrono::system_clock::now();
  writer.write(sent);
  T received{};
  tandem::bus::SampleInfo info;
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
  const auto source = std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::nanoseconds(info.source_timestamp_ns)));
  EXPECT_GE(source, before - 1s);
  EXPECT_LE(source, before + 5s);
  EXPECT_GE(info.reception_ns, info.source_timestamp_ns - 1'000'000);
  EXPECT_FALSE(reader.take(received)) << "exactly one sample was written";
}

TEST_F(FastBus, EveryMessageTypeRoundTripsWithEveryField) {
  auto pub = participant("roundtrip-pub");
  auto sub = participant("roundtrip-sub");
  EXPECT_EQ(pub.library_version(), "Fast DDS 2.9.1");
  std::apply([&](auto... types) { (round_trip<decltype(types)>(pub, sub), ...); }, msg::AllMessages{});
}

// The serialized take gives the bytes the middleware carried, undecoded: for every type, Fast
// DDS's own serialization, which is the XCDR1 of record::encode_cdr padded as the wire has it.
TEST_F(FastBus, TakeSerializedGivesTheWireBytes) {
  auto pub = participant("serialized-pub");
  auto sub = participant("serialized-sub");
  int start = 1;
  std::apply(
      [&](auto... proto) {
        auto one = [&](auto tag) {
          using T = decltype(tag);
          SCOPED_TRACE(T::kTypeName);
          const std::string topic = std::string("test/serialized/") + (T::kTypeName + 8);
          Qos qos;
          qos.history_depth = 4;
          auto reader = sub.reader<T>(topic, qos);
          auto writer = pub.writer<T>(topic, qos);
          ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
          ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
          const T sent = filled<T>(start);
          start += 1000;
          writer.write(sent);
          ASSERT_TRUE(reader.wait(5s));
          std::vector<std::uint8_t> bytes;
          tandem::bus::SampleInfo info;
          ASSERT_TRUE(reader.take_serialized(bytes, &info));
          // The wire form of encode_cdr's bytes: padded with zeros to a multiple of 4, the pad
          // counted in the encapsulation options' low two bits by Cyclone DDS, left 0 by Fast DDS 2.9.
          // A re-encoded sample has neither (the recorder once stored those).
          const std::vector<std::uint8_t> encoded = tandem::record::encode_cdr(sent);
          const std::size_t pad = (4 - encoded.size() % 4) % 4;
          ASSERT_EQ(bytes.size(), encoded.size() + pad);
          EXPECT_EQ(bytes[3], 0) << "encapsulation options";
          std::vector<std::uint8_t> unpadded(bytes.begin(), bytes.begin() + static_cast<long>(encoded.size()));
          unpadded[3] = 0;
          EXPECT_EQ(unpadded, encoded);
          EXPECT_EQ(std::vector<std::uint8_t>(bytes.end() - static_cast<long>(pad), bytes.end()), std::vector<std::uint8_t>(pad, 0));
          EXPECT_GT(info.source_timestamp_ns, 0);
          EXPECT_FALSE(reader.take_serialized(bytes)) << "exactly one sample was written";
          // The typed take still decodes (the capture is only the serialized take's).
          writer.write(sent);
          T again{};
          ASSERT_TRUE(take_within(reader, again, 5s, nullptr));
          EXPECT_EQ(again, sent);
        };
        (one(proto), ...);
      },
      msg::AllMessages{});
}

TEST_F(FastBus, KeyedTopicKeepsInstancesApart) {
  auto pub = participant("keyed-pub");
  auto sub = participant("keyed-sub");
  Qos qos;
  qos.history_depth = 1;  // per instance
  auto reader = sub.reader<msg::Allocation>("test/keyed", qos);
  auto writer = pub.writer<msg::Allocation>("test/keyed", qos);
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  msg::Allocation a;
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
  }
  // Depth 1 per instance: the last sample of each UAV, none lost to another UAV's sample.
  EXPECT_EQ(latest, (std::map<int, double>{{1, 11.0}, {2, 21.0}, {3, 30.0}}));
}

TEST_F(FastBus, WaitReportsDataAndTimesOut) {
  auto pub = participant("wait-pub");
  auto sub = participant("wait-sub");
  auto reader = sub.reader<msg::WrenchCmd>("test/wait", Qos{});
  auto writer = pub.writer<msg::WrenchCmd>("test/wait", Qos{});
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));

  auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(reader.wait(200ms));
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_GE(waited, 180ms);
  EXPECT_LT(waited, 2s);

  msg::WrenchCmd w;
  w.thrust_n = 42.5;
  std::thread later([&] {
    std::this_thread::sleep_for(50ms);
    writer.write(w);
  });
  start = std::chrono::steady_clock::now();
  EXPECT_TRUE(reader.wait(5s));
  EXPECT_LT(std::chrono::steady_clock::now() - start, 3s) << "wait() returned late";
  later.join();
  msg::WrenchCmd got;
  ASSERT_TRUE(reader.take(got));
  EXPECT_EQ(got.thrust_n, 42.5);
  EXPECT_FALSE(reader.wait(50ms)) << "nothing left unread";
}

TEST_F(FastBus, OnSampleDeliversEverySampleOnTheMiddlewareThread) {
  auto pub = participant("listener-pub");
  auto sub = participant("listener-sub");
  Qos qos;
  qos.history_depth = 32;
  auto reader = sub.reader<msg::HumanWrench>("test/listener", qos);
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<uint64_t> seqs;
  std::set<std::thread::id> threads;
  reader.on_sample([&](const msg::HumanWrench& s, const tandem::bus::SampleInfo& info) {
    std::lock_guard lock(mutex);
    EXPECT_GT(info.source_timestamp_ns, 0);
    EXPECT_DOUBLE_EQ(s.force_n[2], static_cast<double>(s.header.seq) * 2);
    seqs.push_back(s.header.seq);
    threads.insert(std::this_thread::get_id());
    cv.notify_all();
  });
  auto writer = pub.writer<msg::HumanWrench>("test/listener", qos);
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
  EXPECT_FALSE(threads.count(std::this_thread::get_id()));
}

TEST_F(FastBus, MatchedCountsFollowReadersAndWriters) {
  auto pub = participant("match-pub");
  auto sub = participant("match-sub");
  auto writer = pub.writer<msg::PlantState>("test/match", Qos{});
  EXPECT_EQ(writer.status().matched_readers, 0);
  EXPECT_FALSE(writer.wait_for_readers(1, 100ms));
  auto r1 = sub.reader<msg::PlantState>("test/match", Qos{});
  {
    auto r2 = sub.reader<msg::PlantState>("test/match", Qos{});
    ASSERT_TRUE(writer.wait_for_readers(2, kMatchTimeout));
    EXPECT_EQ(writer.status().matched_readers, 2);
    ASSERT_TRUE(r2.wait_for_writers(1, kMatchTimeout));
    EXPECT_EQ(r2.status().matched_writers, 1);
  }
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (writer.status().matched_readers != 1 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(writer.status().matched_readers, 1) << "a destroyed reader stays matched";
  ASSERT_TRUE(r1.wait_for_writers(1, kMatchTimeout));
  EXPECT_EQ(r1.status().matched_writers, 1);
}

TEST_F(FastBus, TransientLocalLateJoinerGetsTheLastSample) {
  auto pub = participant("tl-pub");
  Qos qos;
  qos.durability = Durability::transient_local;
  qos.history_depth = 1;
  auto writer = pub.writer<msg::Reference>("test/transient_local", qos);
  for (uint64_t i = 1; i <= 3; ++i) {
    msg::Reference r;
    r.header.seq = i;
    r.phase = static_cast<uint8_t>(i);
    writer.write(r);
  }
  auto sub = participant("tl-sub");
  auto reader = sub.reader<msg::Reference>("test/transient_local", qos);
  ASSERT_TRUE(reader.wait_for_writers(1, kMatchTimeout));
  msg::Reference got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  EXPECT_EQ(got.header.seq, 3u);
  EXPECT_EQ(got.phase, 3);
  EXPECT_FALSE(take_within(reader, got, 200ms)) << "depth 1: only the last sample is kept";
}

TEST_F(FastBus, DeadlineMissedIsCountedWhenTheWriterStops) {
  auto pub = participant("deadline-pub");
  auto sub = participant("deadline-sub");
  Qos qos;
  qos.deadline = 50ms;
  qos.liveliness_lease = 300ms;
  auto reader = sub.reader<msg::FtRaw>("test/deadline", qos);
  auto writer = pub.writer<msg::FtRaw>("test/deadline", qos);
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

TEST_F(FastBus, AliveWritersFollowTheWriter) {
  auto sub = participant("liveliness-sub");
  Qos qos;
  qos.liveliness_lease = 200ms;
  auto reader = sub.reader<msg::RotorCmd>("test/liveliness", qos);
  {
    auto pub = participant("liveliness-pub");
    auto writer = pub.writer<msg::RotorCmd>("test/liveliness", qos);
    ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
    writer.write(msg::RotorCmd{});
    msg::RotorCmd got;
    ASSERT_TRUE(take_within(reader, got, 5s));
    const auto until = std::chrono::steady_clock::now() + 2s;
    while (reader.status().alive_writers != 1 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(5ms);
    }
    EXPECT_EQ(reader.status().alive_writers, 1);
  }
  const auto until = std::chrono::steady_clock::now() + 3s;
  while (reader.status().alive_writers != 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(reader.status().alive_writers, 0);
}

// ---------------------------------------------------------------------------------------------
// Configuration errors

std::string temp_file(const std::string& name, const std::string& content) {
  const auto path = fs::temp_directory_path() / (name + "-" + std::to_string(getpid()) + ".xml");
  std::ofstream(path) << content;
  return path.string();
}

std::string error_of(const ParticipantConfig& c) {
  try {
    Participant::create(Vendor::fastdds, c);
  } catch (const BusError& e) {
    return e.what();
  }
  return "";
}

TEST_F(FastBus, UnknownNetworkProfileIsRefused) {
  auto c = config("bad-network");
  c.network_profile = "wifi";
  const auto what = error_of(c);
  EXPECT_NE(what.find("'wifi'"), std::string::npos) << what;
  EXPECT_NE(what.find("localhost or lan"), std::string::npos) << what;
}

TEST_F(FastBus, NegativeParticipantLeaseIsRefused) {
  auto c = config("negative-lease");
  c.participant_lease_ms = -5;
  const auto what = error_of(c);
  EXPECT_NE(what.find("participant_lease_ms -5"), std::string::npos) << what;
}

TEST_F(FastBus, MissingProfileFileIsRefused) {
  auto c = config("missing-profile");
  c.profile_file = "/nonexistent/tandem-profile.xml";
  const auto what = error_of(c);
  EXPECT_NE(what.find("/nonexistent/tandem-profile.xml"), std::string::npos) << what;
  EXPECT_NE(what.find("does not exist"), std::string::npos) << what;
}

TEST_F(FastBus, MalformedProfileFileIsRefused) {
  auto c = config("bad-profile");
  c.profile_file = temp_file("tandem-bad-profile",
                             "<dds><profiles><participant profile_name=\"p\" "
                             "is_default_profile=\"true\"><rtps></participant></profiles>");
  const auto what = error_of(c);
  fs::remove(c.profile_file);
  EXPECT_NE(what.find("could not load profile file"), std::string::npos) << what;
  EXPECT_NE(what.find(c.profile_file), std::string::npos) << what;
}

TEST_F(FastBus, ProfileThatIsNotLoopbackOnlyIsRefusedForLocalhost) {
  // Well-formed, but with Fast DDS's built-in transports (every interface, shared memory).
  auto c = config("open-profile");
  c.profile_file = temp_file("tandem-open-profile",
                             "<?xml version=\"1.0\"?><dds xmlns=\"http://www.eprosima.com/XMLSchemas/"
                             "fastRTPS_Profiles\"><profiles><participant profile_name=\"open\" "
                             "is_default_profile=\"true\"><rtps><name>open</name></rtps>"
                             "</participant></profiles></dds>");
  const auto what = error_of(c);
  fs::remove(c.profile_file);
  EXPECT_NE(what.find("useBuiltinTransports false"), std::string::npos) << what;
}

TEST_F(FastBus, LoopbackProfileFileIsUsed) {
  auto c = config("file-profile");
  c.profile_file = temp_file(
      "tandem-file-profile",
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
</profiles></dds>)");
  auto from_file = Participant::create(Vendor::fastdds, c);
  auto builtin = participant("builtin-profile");
  auto reader = builtin.reader<msg::WrenchCmd>("test/file_profile", Qos{});
  auto writer = from_file.writer<msg::WrenchCmd>("test/file_profile", Qos{});
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  msg::WrenchCmd w;
  w.moment_nm = {1, 2, 3};
  writer.write(w);
  msg::WrenchCmd got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  EXPECT_EQ(got, w);
  // A second participant from the same file (Fast DDS refuses to load a profile twice).
  EXPECT_NO_THROW(Participant::create(Vendor::fastdds, c));
  fs::remove(c.profile_file);
}

TEST_F(FastBus, LanProfileWithUnicastPeersWorksOnLoopback) {
  // The lan template bound to the loopback address: its unicast-peer path, kept on this host.
  auto c = config("lan-a");
  c.network_profile = "lan";
  c.lan_interface = "127.0.0.1";
  c.lan_peers = {"127.0.0.1"};
  auto a = Participant::create(Vendor::fastdds, c);
  c.name = "lan-b";
  auto b = Participant::create(Vendor::fastdds, c);
  auto reader = b.reader<msg::Heartbeat>("test/lan", Qos{});
  auto writer = a.writer<msg::Heartbeat>("test/lan", Qos{});
  ASSERT_TRUE(writer.wait_for_readers(1, kMatchTimeout));
  msg::Heartbeat h;
  h.service = "lan";
  writer.write(h);
  msg::Heartbeat got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  EXPECT_EQ(got.service, "lan");

  auto bad = config("lan-bad");
  bad.network_profile = "lan";
  bad.lan_interface = "127.0.0.1";
  bad.lan_peers = {"not-an-address"};
  EXPECT_NE(error_of(bad).find("'not-an-address' is not an IPv4 address"), std::string::npos);
}

TEST_F(FastBus, IncompleteEnclaveIsRefusedNamingTheFile) {
  auto c = config("secure");
  c.security_dir = "/tmp/no-such-tandem-enclave";
  const std::string e = error_of(c);
  EXPECT_NE(e.find("/tmp/no-such-tandem-enclave/identity_ca.cert.pem is missing"), std::string::npos) << e;
}

// Security really is on in the participant (asked of the participant, not of the
// configuration), off without it, and the grant is enforced on this participant's endpoints.
TEST_F(FastBus, SecurityIsActiveAndTheGrantIsEnforced) {
  {
    auto c = config("bus-secure");
    c.security_dir = tandem::test::test_keystore() + "/enclaves/bus-secure";
    auto p = Participant::create(Vendor::fastdds, c);
    EXPECT_TRUE(p.security_active());
    auto granted = p.writer<msg::Heartbeat>("test/secure", Qos{});
    EXPECT_TRUE(static_cast<bool>(granted));
    try {
      p.writer<msg::Heartbeat>("test/not_granted", Qos{});
      ADD_FAILURE() << "a writer on a topic outside the grant was created";
    } catch (const BusError& e) {
      EXPECT_NE(std::string(e.what()).find("permissions.xml"), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(participant("plain").security_active());
}

TEST_F(FastBus, UnknownTypeAndBadQosAreRefused) {
  auto p = participant("bad-entities");
  try {
    p.raw()->create_writer("test/unknown", "tandem::NoSuchType", Qos{});
    ADD_FAILURE() << "no error for an unknown type";
  } catch (const BusError& e) {
    EXPECT_NE(std::string(e.what()).find("tandem::NoSuchType"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("tandem::PlantState"), std::string::npos) << e.what();
  }
  Qos zero_depth;
  zero_depth.history_depth = 0;
  EXPECT_THROW(p.reader<msg::PlantState>("test/depth", zero_depth), BusError);
  auto w = p.writer<msg::PlantState>("test/typed", Qos{});
  EXPECT_THROW(p.reader<msg::WrenchCmd>("test/typed", Qos{}), BusError)
      << "one topic name, two types";
}

TEST_F(FastBus, ProcessMapsFastDdsAndNotCyclone) {
  auto p = participant("maps");
  const auto maps = read_file("/proc/self/maps");
  EXPECT_NE(maps.find("libfastrtps"), std::string::npos);
  EXPECT_NE(maps.find("libtandem_bus_fastdds.so"), std::string::npos);
  EXPECT_EQ(maps.find("libddsc"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Cross-process, through the bus_peer helper


void ping_pong_through(const std::string& vendor) {
  const std::string program = std::string(TANDEM_TEST_BIN_DIR) + "/bus_peer";
  if (!fs::exists(program)) GTEST_SKIP() << program << " not built: no cross-process test";
  if (vendor == "cyclonedds" &&
      !fs::exists(std::string(TANDEM_TEST_BIN_DIR) + "/../lib/libtandem_bus_cyclonedds.so")) {
    GTEST_SKIP() << "the Cyclone DDS backend is not built: no cross-vendor test";
  }
  auto p = participant("pinger");
  auto pong = p.reader<msg::PlantState>("test/pong", Qos{});
  auto ping = p.writer<msg::PlantState>("test/ping", Qos{});
  Peer peer({"--dds", vendor, "--mode", "echo"}, program);
  ASSERT_TRUE(peer.wait_for_line("ready", 30s)) << "bus_peer said: " << peer.output();
  ASSERT_TRUE(ping.wait_for_readers(1, kMatchTimeout));
  ASSERT_TRUE(pong.wait_for_writers(1, kMatchTimeout));
  for (int i = 1; i <= 100; ++i) {
    auto sent = filled<msg::PlantState>(i);
    sent.header.seq = static_cast<uint64_t>(i);
    ping.write(sent);
    msg::PlantState got;
    bool matched = false;
    const auto until = std::chrono::steady_clock::now() + 5s;
    while (!matched && std::chrono::steady_clock::now() < until) {
      if (!take_within(pong, got, 100ms)) continue;
      matched = got.header.seq == sent.header.seq;
    }
    ASSERT_TRUE(matched) << "no echo of sample " << i << " through " << vendor;
    got.header.stamp_ns = sent.header.stamp_ns;  // the echo may restamp
    EXPECT_EQ(got, sent) << "sample " << i;
  }
}

TEST_F(FastBus, PingPongThroughFastDdsPeerProcess) { ping_pong_through("fastdds"); }
TEST_F(FastBus, PingPongThroughCycloneDdsPeerProcess) { ping_pong_through("cyclonedds"); }

}  // namespace

// A writer that dies without saying goodbye is seen as not alive once its lease runs out.
TEST_F(FastBus, LivelinessLossIsCountedWhenAWriterProcessIsKilled) {
  const std::string program = std::string(TANDEM_TEST_BIN_DIR) + "/bus_peer";
  if (!fs::exists(program)) GTEST_SKIP() << program << " not built: no cross-process test";
  auto p = participant("liveliness-watcher");
  Qos qos;
  qos.liveliness_lease = 300ms;
  auto reader = p.reader<msg::PlantState>("test/killed", qos);
  Peer peer({"--dds", "fastdds", "--mode", "pub", "--topic", "test/killed", "--lease-ms", "300", "--period-ms", "20",
             "--name", "doomed"});
  ASSERT_TRUE(peer.wait_for_line("ready", 30s)) << "bus_peer said: " << peer.output();
  msg::PlantState got;
  ASSERT_TRUE(take_within(reader, got, 5s));
  // The liveliness status may follow the first sample.
  const auto alive_until = std::chrono::steady_clock::now() + 3s;
  while (reader.status().alive_writers != 1 && std::chrono::steady_clock::now() < alive_until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(reader.status().alive_writers, 1);
  EXPECT_EQ(reader.status().liveliness_changes, 0u);
  peer.kill_hard();
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (reader.status().liveliness_changes == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  const auto s = reader.status();
  EXPECT_EQ(s.liveliness_changes, 1u);
  EXPECT_EQ(s.alive_writers, 0);
}
