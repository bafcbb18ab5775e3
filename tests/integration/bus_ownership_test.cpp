// EXCLUSIVE ownership across processes and vendors, the DDS mechanism of hot standby
// (docs/failsafe.md, "Hot standby"): three writer processes of strength 30, 20 and 10 publish
// the same topic to a reader process; the reader takes only the strongest live writer's
// samples; after a SIGKILL of the strongest (liveliness lease expiry) it takes the next one's,
// and after a clean exit of that one (the writer is unmatched) the weakest one's. Writers on
// either vendor and mixed, the reader on Cyclone DDS (see the note at the end for Fast DDS).
// The failover times are printed, not asserted (a shared machine).
#include <gtest/gtest.h>

#include "peer.hpp"
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace std::chrono_literals;

namespace {

using tandem::test::Peer;

const std::string kBinDir = TANDEM_TEST_BIN_DIR;
constexpr int kLeaseMs = 20;   // the hot-standby topics' lease (control.standby.liveliness_lease_ms)

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A bus_peer child with its stdin and stdout on pipes; closing stdin makes it exit cleanly.

struct Sample {
  long seq = 0;
  long mark = -1;
  int64_t rx_ns = 0;
  long lost = 0;   // the reader's liveliness losses (alive -> not alive) before this sample
};

std::optional<Sample> parse(const std::string& line) {
  if (line.rfind("sample ", 0) != 0) return std::nullopt;
  Sample s;
  std::istringstream in(line.substr(7));
  for (std::string kv; in >> kv;) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "seq") s.seq = std::stol(v);
    if (k == "mark") s.mark = std::stol(v);
    if (k == "rx_ns") s.rx_ns = std::stoll(v);
    if (k == "lost") s.lost = std::stol(v);
  }
  return s;
}

struct Pairing {
  std::string strong, middle, weak, reader;
};

std::string name_of(const testing::TestParamInfo<Pairing>& info) {
  auto v = [](const std::string& s) { return s == "fastdds" ? std::string("Fast") : std::string("Cyclone"); };
  const auto& p = info.param;
  return v(p.strong) + v(p.middle) + v(p.weak) + "To" + v(p.reader);
}

class ExclusiveOwnership : public testing::TestWithParam<Pairing> {};

// Reads the reader's samples until `done(sample)` or the timeout; returns them.
std::vector<Sample> collect(Peer& reader, const std::function<bool(const Sample&)>& done, std::chrono::milliseconds timeout) {
  std::vector<Sample> got;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    auto l = reader.line(100ms);
    if (!l) continue;
    if (auto s = parse(*l)) {
      got.push_back(*s);
      if (done(*s)) break;
    }
  }
  return got;
}

// After the reader switched to the writer marked `mark`: reads until `count` of its samples
// have come, counting the other writers' samples taken meanwhile. With `lost_at_switch`, only
// those before a later liveliness loss of the reader count (a 20 ms lease can expire on a
// loaded machine, and a weaker writer may then legitimately win for a while).
struct SinceSwitch {
  int taken = 0;    // samples of `mark`
  int others = 0;
};
SinceSwitch samples_since_switch(Peer& reader, long mark, std::optional<long> lost_at_switch, int count) {
  SinceSwitch got;
  collect(
      reader,
      [&](const Sample& s) {
        if (s.mark == mark) ++got.taken;
        else if (!lost_at_switch || s.lost == *lost_at_switch) ++got.others;
        return got.taken >= count;
      },
      10s);
  return got;
}

// A writer of `topic` with EXCLUSIVE ownership of `strength`, its samples marked with it.
// participant_lease_ms: the lease its participant announces (0: the profile's).
std::unique_ptr<Peer> owner_peer(const std::string& topic, const std::string& vendor, int strength,
                                 int participant_lease_ms = 0) {
  return std::make_unique<Peer>(std::vector<std::string>{
      "--dds", vendor, "--mode", "pub", "--topic", topic, "--strength", std::to_string(strength), "--lease-ms",
      std::to_string(kLeaseMs), "--period-ms", "2", "--depth", "1", "--name", "owner-" + std::to_string(strength),
      "--participant-lease-ms", std::to_string(participant_lease_ms)});
}

// The reader requests the writers' lease: Fast DDS tracks a writer's liveliness only for a
// reader with a finite lease, and with the reader's own lease.
std::vector<std::string> owned_reader_args(const std::string& topic, const std::string& vendor,
                                           int participant_lease_ms = 0) {
  return {"--dds", vendor, "--mode", "sub", "--topic", topic, "--exclusive", "--depth", "100", "--lease-ms",
          std::to_string(kLeaseMs), "--name", "owned-reader", "--participant-lease-ms",
          std::to_string(participant_lease_ms)};
}

TEST_P(ExclusiveOwnership, ReaderFollowsTheStrongestLiveWriter) {
  const Pairing& p = GetParam();
  const std::string topic = "test/ownership/" + name_of({p, 0});
  Peer reader(owned_reader_args(topic, p.reader));
  auto strong = owner_peer(topic, p.strong, 30);
  auto middle = owner_peer(topic, p.middle, 20);
  auto weak = owner_peer(topic, p.weak, 10);
  ASSERT_TRUE(reader.wait_for_line("ready", 20s)) << "the reader never matched a writer";

  // Phase 1, all three alive: once the strongest writer's samples arrive, only its samples.
  // Discovery takes a while (and at 2 ms per sample the reader's first samples may come from a
  // writer discovered earlier), so look at the 300 samples after the first strong one. A
  // weaker writer may legitimately win only after the reader saw a liveliness loss (a 20 ms
  // lease can expire on a loaded machine): those are counted apart.
  int strong_seen = 0, others_after_strong = 0, others_after_a_loss = 0;
  long lost_at_first_strong = -1;
  collect(
      reader,
      [&](const Sample& s) {
        if (s.mark == 30) {
          if (strong_seen++ == 0) lost_at_first_strong = s.lost;
        } else if (strong_seen > 0) {
          ++(s.lost > lost_at_first_strong ? others_after_a_loss : others_after_strong);
        }
        return strong_seen >= 300;
      },
      20s);
  ASSERT_GE(strong_seen, 300) << "the strongest writer's samples did not arrive";
  EXPECT_EQ(others_after_strong, 0) << "samples of a weaker writer were taken while the strongest was alive";
  if (others_after_a_loss > 0) {
    std::printf("[ note ] %d samples of a weaker writer after a spurious liveliness loss\n", others_after_a_loss);
  }

  // Phase 2: SIGKILL of the strongest. Its liveliness lease expires; the middle one takes over.
  const int64_t killed_ns = now_ns();
  strong->kill_hard();
  auto after_kill = collect(reader, [](const Sample& s) { return s.mark == 20; }, 10s);
  ASSERT_FALSE(after_kill.empty());
  ASSERT_EQ(after_kill.back().mark, 20) << "the next-strongest writer never took over after the kill";
  const double kill_failover_ms = (after_kill.back().rx_ns - killed_ns) / 1e6;
  // Only the middle one's from now on (the weakest must not win while the middle one lives).
  const SinceSwitch middle_only = samples_since_switch(reader, 20, after_kill.back().lost, 100);
  EXPECT_GE(middle_only.taken, 100);
  EXPECT_EQ(middle_only.others, 0) << "the weakest writer's samples were taken while a stronger one was alive";

  // Phase 3: clean exit of the middle one (its writer is deleted and unmatched).
  const int64_t stopped_ns = now_ns();
  middle->stop();
  auto after_stop = collect(reader, [](const Sample& s) { return s.mark == 10; }, 10s);
  ASSERT_FALSE(after_stop.empty());
  ASSERT_EQ(after_stop.back().mark, 10) << "the weakest writer never took over after the clean exit";
  const double stop_failover_ms = (after_stop.back().rx_ns - stopped_ns) / 1e6;
  std::printf("[ measured ] %s: lease %d ms, failover after SIGKILL %.1f ms, after a clean exit %.1f ms\n",
              name_of({p, 0}).c_str(), kLeaseMs, kill_failover_ms, stop_failover_ms);
}

// The hot-standby takeover (runtime::StandbyRepublisher): a backup that sees the chain stand
// still raises its writers' strength above the primary's. Readers of both vendors follow a
// strength change at once, a Fast DDS reader included, which keeps a killed owner until the
// owner's participant lease (10-20 s) runs out.
// A reader (p.reader), a writer of strength 30 (p.strong) and one of 10 (p.weak) on `topic`,
// every participant announcing `participant_lease_ms` (0: the profile's); returns once the
// strong writer's samples flow.
struct OwnedPair {
  std::unique_ptr<Peer> reader, strong, weak;
};
void start_owned_pair(OwnedPair& pair, const std::string& topic, const Pairing& p, int participant_lease_ms = 0) {
  pair.reader = std::make_unique<Peer>(owned_reader_args(topic, p.reader, participant_lease_ms));
  pair.strong = owner_peer(topic, p.strong, 30, participant_lease_ms);
  pair.weak = owner_peer(topic, p.weak, 10, participant_lease_ms);
  ASSERT_TRUE(pair.reader->wait_for_line("ready", 20s)) << "the reader never matched a writer";
  int strong_seen = 0;
  collect(*pair.reader, [&](const Sample& s) { return s.mark == 30 && ++strong_seen >= 100; }, 20s);
  ASSERT_GE(strong_seen, 100) << "the strongest writer's samples did not arrive";
}

class RaisedStrength : public testing::TestWithParam<Pairing> {
 protected:
  void start(const std::string& topic) { start_owned_pair(pair_, topic, GetParam()); }
  OwnedPair pair_;
};

// strong and weak writers, reader (middle unused).
std::string raised_name(const Pairing& p) {
  auto v = [](const std::string& s) { return s == "fastdds" ? std::string("Fast") : std::string("Cyclone"); };
  return v(p.strong) + v(p.weak) + "To" + v(p.reader);
}

TEST_P(RaisedStrength, ReaderTakesTheRaisedWriterFromALiveOwner) {
  const Pairing& p = GetParam();
  const std::string topic = "test/raised_live/" + raised_name(p);
  ASSERT_NO_FATAL_FAILURE(start(topic));
  Peer& reader = *pair_.reader;

  const int64_t raised_ns = now_ns();
  pair_.weak->send("strength 40");
  auto after = collect(reader, [](const Sample& s) { return s.mark == 10; }, 5s);
  ASSERT_FALSE(after.empty());
  ASSERT_EQ(after.back().mark, 10) << "the reader kept the old owner after the other writer's strength rose above it";
  // From now on only the raised writer's samples (unless a lease expired on a loaded machine).
  const SinceSwitch raised = samples_since_switch(reader, 10, after.back().lost, 100);
  EXPECT_GE(raised.taken, 100);
  EXPECT_EQ(raised.others, 0) << "the old owner's samples were taken after the other writer outranked it";
  std::printf("[ measured ] %s: switch to the raised writer after %.1f ms\n", raised_name(p).c_str(),
              (after.back().rx_ns - raised_ns) / 1e6);
}

TEST_P(RaisedStrength, ReaderTakesTheRaisedWriterAfterTheOwnerIsKilled) {
  const Pairing& p = GetParam();
  const std::string topic = "test/raised_kill/" + raised_name(p);
  ASSERT_NO_FATAL_FAILURE(start(topic));
  Peer& reader = *pair_.reader;

  // As in the system: the backup raises its strength once the chain has stood still for a
  // while after the kill (two leases here).
  const int64_t killed_ns = now_ns();
  pair_.strong->kill_hard();
  std::this_thread::sleep_for(std::chrono::milliseconds(2 * kLeaseMs));
  pair_.weak->send("strength 40");
  // Well under the killed participant's lease (10 s Cyclone, 20 s Fast DDS), after which a
  // Fast DDS reader would switch anyway.
  auto after = collect(reader, [](const Sample& s) { return s.mark == 10; }, 3s);
  ASSERT_FALSE(after.empty()) << "no sample at all after the kill";
  ASSERT_EQ(after.back().mark, 10) << "the raised writer did not take over within 3 s of the kill";
  std::printf("[ measured ] %s: takeover %.1f ms after the SIGKILL (raised %d ms after it)\n",
              raised_name(p).c_str(), (after.back().rx_ns - killed_ns) / 1e6, 2 * kLeaseMs);
}

INSTANTIATE_TEST_SUITE_P(Vendors, RaisedStrength,
                         testing::Values(Pairing{"fastdds", "", "fastdds", "fastdds"},
                                         Pairing{"cyclonedds", "", "cyclonedds", "fastdds"},
                                         Pairing{"cyclonedds", "", "fastdds", "fastdds"},
                                         Pairing{"fastdds", "", "cyclonedds", "cyclonedds"},
                                         Pairing{"cyclonedds", "", "cyclonedds", "cyclonedds"}),
                         [](const testing::TestParamInfo<Pairing>& info) { return raised_name(info.param); });

// Hot standby's participant lease (control.standby.participant_lease_ms): every participant
// announces a short lease, so that a reader removes a killed owner's participant, and with it
// the owner, that long after its last announcement. That is how a Fast DDS 2.9 reader gives up
// a killed owner; with the profiles' leases (10 s Cyclone, 20 s Fast DDS) it would take that
// long, so the 3 s limit below fails without the setting.
constexpr int kParticipantLeaseMs = 150;

class ParticipantLease : public testing::TestWithParam<Pairing> {};

TEST_P(ParticipantLease, ReaderGivesUpAKilledOwnerWithItsParticipant) {
  const Pairing& p = GetParam();
  const std::string topic = "test/participant_lease/" + raised_name(p);
  OwnedPair pair;
  ASSERT_NO_FATAL_FAILURE(start_owned_pair(pair, topic, p, kParticipantLeaseMs));
  Peer& reader = *pair.reader;

  const int64_t killed_ns = now_ns();
  pair.strong->kill_hard();
  auto after = collect(reader, [](const Sample& s) { return s.mark == 10; }, 3s);
  ASSERT_FALSE(after.empty()) << "no sample at all after the kill";
  ASSERT_EQ(after.back().mark, 10) << "the reader did not give up the killed owner within 3 s with a participant lease of "
                                   << kParticipantLeaseMs << " ms";
  // The weaker writer keeps the topic: its participant stays (its announcements go on).
  const SinceSwitch weak_only = samples_since_switch(reader, 10, std::nullopt, 300);
  EXPECT_GE(weak_only.taken, 300) << "the remaining writer's samples stopped after the failover";
  EXPECT_EQ(weak_only.others, 0);
  std::printf("[ measured ] %s: participant lease %d ms, failover %.1f ms after the SIGKILL\n", raised_name(p).c_str(),
              kParticipantLeaseMs, (after.back().rx_ns - killed_ns) / 1e6);
}

INSTANTIATE_TEST_SUITE_P(Vendors, ParticipantLease,
                         testing::Values(Pairing{"fastdds", "", "fastdds", "fastdds"},
                                         Pairing{"cyclonedds", "", "cyclonedds", "fastdds"},
                                         Pairing{"cyclonedds", "", "fastdds", "fastdds"},
                                         Pairing{"fastdds", "", "cyclonedds", "cyclonedds"}),
                         [](const testing::TestParamInfo<Pairing>& info) { return raised_name(info.param); });

// Readers on Cyclone DDS only: a Fast DDS 2.9 reader does not give up an owner whose liveliness
// lease expired; it takes the next writer only once the owner is unmatched, when the killed
// participant's lease (10 s Cyclone, 20 s Fast DDS by default) has run out (docs/failsafe.md).
INSTANTIATE_TEST_SUITE_P(Vendors, ExclusiveOwnership,
                         testing::Values(Pairing{"cyclonedds", "cyclonedds", "cyclonedds", "cyclonedds"},
                                         Pairing{"fastdds", "fastdds", "fastdds", "cyclonedds"},
                                         Pairing{"fastdds", "cyclonedds", "fastdds", "cyclonedds"},
                                         Pairing{"cyclonedds", "fastdds", "cyclonedds", "cyclonedds"}),
                         name_of);

}  // namespace
