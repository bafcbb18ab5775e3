// bus_peer: a small Tandem bus process for integration tests, on either DDS vendor.
//
//   bus_peer --dds fastdds|cyclonedds --mode echo|pub|sub [options]
//
//   echo  take tandem::PlantState samples from --in (default test/ping) and write each one,
//         unchanged, to --out (default test/pong)
//   pub   write PlantState on --topic (default test/ping): header.seq 1, 2, ... every
//         --period-ms (default 10), --count samples (default 0: until stopped)
//   sub   print "sample seq=<seq> step=<step> mark=<mark> rx_ns=<ns> lost=<n>" for every
//         PlantState taken from --topic (mark: the writer's --strength, rx_ns: CLOCK_REALTIME
//         when taken, lost: the reader's liveliness losses so far);
//         exits after --count samples if given; "writers matched=M alive=A" whenever the
//         reader's matched or alive writer count changes
//
// Options: --name NAME (participant name, default bus_peer), --lease-ms MS (liveliness lease),
// --participant-lease-ms MS (the lease the participant announces; ParticipantConfig),
// --deadline-ms MS, --transient-local, --best-effort, --depth N, --no-stdin,
// --strength N (pub: EXCLUSIVE ownership with that strength; the samples carry N as their
// mark in position_m[0]), --exclusive (sub: EXCLUSIVE ownership).
//
// pub with --strength reads commands from stdin: a line "strength N" changes the writer's
// ownership strength to N (the mark stays), and it answers "strength N set".
//
// Prints "ready" on stdout once its endpoints are matched (echo: its reader and its writer;
// pub: a reader; sub: a writer). Exits on SIGTERM/SIGINT, or when stdin reaches end of file
// (so a test that dies takes its peers with it) unless --no-stdin. Uses only tandem::bus, so it
// exercises whichever backend --dds names. The domain comes from $TANDEM_DOMAIN_ID; the network
// profile is the built-in loopback-only one.
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tandem/bus/bus.hpp"
#include "tandem/msg/messages.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop = true; }

struct Options {
  std::optional<std::string> dds;
  std::string mode;
  std::string name = "bus_peer";
  std::string in = "test/ping";
  std::string out = "test/pong";
  std::string topic = "test/ping";
  long count = 0;
  long period_ms = 10;
  long lease_ms = 0;
  long participant_lease_ms = 0;   // 0: the profile's
  long deadline_ms = 0;
  long strength = -1;   // < 0: shared ownership
  int depth = 0;
  bool exclusive = false;
  bool transient_local = false;
  bool best_effort = false;
  bool watch_stdin = true;
};

[[noreturn]] void usage(const std::string& error) {
  std::cerr << "bus_peer: " << error << "\n"
            << "usage: bus_peer --dds fastdds|cyclonedds --mode echo|pub|sub [--in T] [--out T] "
               "[--topic T] [--count N] [--period-ms MS] [--lease-ms MS] [--participant-lease-ms MS] [--deadline-ms MS] "
               "[--depth N] [--transient-local] [--best-effort] [--strength N] [--exclusive] "
               "[--name NAME] [--no-stdin]\n";
  std::exit(2);
}

long to_long(const std::string& flag, const std::string& value) {
  char* end = nullptr;
  const long v = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || v < 0) usage(flag + ": '" + value + "' is not a non-negative integer");
  return v;
}

Options parse(int argc, char** argv) {
  Options o;
  std::map<std::string, std::string*> strings{
      {"--mode", &o.mode}, {"--name", &o.name}, {"--in", &o.in}, {"--out", &o.out}, {"--topic", &o.topic}};
  std::map<std::string, long*> numbers{{"--count", &o.count},
                                       {"--period-ms", &o.period_ms},
                                       {"--lease-ms", &o.lease_ms},
                                       {"--participant-lease-ms", &o.participant_lease_ms},
                                       {"--deadline-ms", &o.deadline_ms},
                                       {"--strength", &o.strength}};
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--dds") {
      o.dds = value();
    } else if (auto s = strings.find(arg); s != strings.end()) {
      *s->second = value();
    } else if (auto n = numbers.find(arg); n != numbers.end()) {
      *n->second = to_long(arg, value());
    } else if (arg == "--depth") {
      o.depth = static_cast<int>(to_long(arg, value()));
    } else if (arg == "--transient-local") {
      o.transient_local = true;
    } else if (arg == "--best-effort") {
      o.best_effort = true;
    } else if (arg == "--exclusive") {
      o.exclusive = true;
    } else if (arg == "--no-stdin") {
      o.watch_stdin = false;
    } else {
      usage("unknown argument '" + arg + "'");
    }
  }
  if (o.mode != "echo" && o.mode != "pub" && o.mode != "sub") usage("--mode must be echo, pub or sub");
  return o;
}

// What arrived on stdin and is not yet a whole line; the whole lines wait in g_commands.
std::string g_stdin_buffer;
std::vector<std::string> g_commands;

// True once stdin is at end of file (the parent closed its end or died). Whole lines read on
// the way are kept in g_commands.
bool stdin_closed() {
  pollfd fd{STDIN_FILENO, POLLIN, 0};
  if (poll(&fd, 1, 0) <= 0) return false;
  if (fd.revents & (POLLHUP | POLLERR | POLLNVAL)) {
    if (!(fd.revents & POLLIN)) return true;
  }
  char buf[256];
  const ssize_t n = read(STDIN_FILENO, buf, sizeof buf);
  if (n <= 0) return n == 0;
  g_stdin_buffer.append(buf, static_cast<std::size_t>(n));
  for (auto pos = g_stdin_buffer.find('\n'); pos != std::string::npos; pos = g_stdin_buffer.find('\n')) {
    g_commands.push_back(g_stdin_buffer.substr(0, pos));
    g_stdin_buffer.erase(0, pos + 1);
  }
  return false;
}

bool should_stop(const Options& o) { return g_stop || (o.watch_stdin && stdin_closed()); }

void say(const std::string& line) {
  std::cout << line << std::endl;  // endl: the parent reads line by line through a pipe
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int run(const Options& o) {
  namespace bus = tandem::bus;
  bus::ParticipantConfig config;
  config.domain_id = bus::resolve_domain_id();
  config.name = o.name;
  config.participant_lease_ms = static_cast<int>(o.participant_lease_ms);
  auto participant = bus::Participant::create(bus::resolve_vendor(o.dds), config);

  bus::Qos qos;
  qos.reliability = o.best_effort ? bus::Reliability::best_effort : bus::Reliability::reliable;
  qos.durability = o.transient_local ? bus::Durability::transient_local : bus::Durability::volatile_;
  qos.history_depth = o.depth > 0 ? o.depth : (o.mode == "pub" ? 1 : 100);
  qos.liveliness_lease = std::chrono::milliseconds(o.lease_ms);
  qos.deadline = std::chrono::milliseconds(o.deadline_ms);
  if (o.strength >= 0 || o.exclusive) qos.ownership = bus::Ownership::exclusive;
  if (o.strength >= 0) qos.ownership_strength = static_cast<int32_t>(o.strength);
  const auto poll_period = std::chrono::milliseconds(20);

  if (o.mode == "echo") {
    auto reader = participant.reader<tandem::msg::PlantState>(o.in, qos);
    auto writer = participant.writer<tandem::msg::PlantState>(o.out, qos);
    bool ready = false;
    tandem::msg::PlantState sample;
    while (!should_stop(o)) {
      if (!ready && reader.status().matched_writers > 0 && writer.status().matched_readers > 0) {
        ready = true;
        say("ready");
      }
      if (!reader.wait(poll_period)) continue;
      while (reader.take(sample)) writer.write(sample);
    }
  } else if (o.mode == "pub") {
    auto writer = participant.writer<tandem::msg::PlantState>(o.topic, qos);
    bool ready = false;
    uint64_t seq = 0;
    auto next = std::chrono::steady_clock::now();
    while (!should_stop(o) && (o.count == 0 || static_cast<long>(seq) < o.count)) {
      if (!ready && writer.status().matched_readers > 0) {
        ready = true;
        say("ready");
      }
      tandem::msg::PlantState s;
      s.header.seq = ++seq;
      s.header.stamp_ns = now_ns();
      s.header.step = static_cast<int64_t>(seq);
      s.time_s = static_cast<double>(seq) * 0.01;
      s.position_m[0] = static_cast<double>(std::max(0L, o.strength));
      for (const auto& command : g_commands) {
        if (command.rfind("strength ", 0) != 0) continue;
        const int32_t strength = static_cast<int32_t>(std::stol(command.substr(9)));
        writer.set_ownership_strength(strength);
        say("strength " + std::to_string(strength) + " set");
      }
      g_commands.clear();
      writer.write(s);
      next += std::chrono::milliseconds(o.period_ms);
      std::this_thread::sleep_until(next);
    }
    // Keep the last sample available (transient-local late joiners) until told to stop.
    while (!should_stop(o)) std::this_thread::sleep_for(poll_period);
  } else {
    auto reader = participant.reader<tandem::msg::PlantState>(o.topic, qos);
    bool ready = false;
    long received = 0;
    tandem::msg::PlantState sample;
    std::pair<int, int> writers{-1, -1};   // matched, alive: printed when they change
    while (!should_stop(o) && (o.count == 0 || received < o.count)) {
      const auto st = reader.status();
      if (!ready && st.matched_writers > 0) {
        ready = true;
        say("ready");
      }
      if (std::pair{st.matched_writers, st.alive_writers} != writers) {
        writers = {st.matched_writers, st.alive_writers};
        say("writers matched=" + std::to_string(writers.first) + " alive=" + std::to_string(writers.second));
      }
      if (!reader.wait(poll_period)) continue;
      while (reader.take(sample)) {
        ++received;
        say("sample seq=" + std::to_string(sample.header.seq) + " step=" + std::to_string(sample.header.step) +
            " mark=" + std::to_string(static_cast<long>(sample.position_m[0])) + " rx_ns=" + std::to_string(now_ns()) +
            " lost=" + std::to_string(reader.status().liveliness_changes));
      }
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Options options = parse(argc, argv);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::cerr << "bus_peer: " << e.what() << "\n";
    return 1;
  }
}
