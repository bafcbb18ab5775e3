// What the three ping-pong benchmark programs share (raw Fast DDS, raw Cyclone DDS, Tandem's
// bus): the command line, the round-trip bookkeeping and the JSON they print. No DDS here: each
// program does its own transport, so that the only difference between them is the middleware
// path under test.
//
// The protocol is the same everywhere: the ping writes a PlantState whose header.seq is the
// round-trip number; the pong's data callback takes it and writes it back on the pong topic;
// the ping's data callback takes the echo, records the round trip and writes the next ping
// from that same callback. No thread hand-off on either side, the pattern Tandem's services use
// (they publish from their subscription callbacks).
#pragma once

#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

namespace tandem::bench {

inline int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct PingPongOptions {
  std::string role;            // "ping" or "pong"
  std::string dds;             // the bus program only: fastdds or cyclonedds
  long samples = 5000;         // measured round trips
  long warmup = 500;           // round trips before measuring
  bool best_effort = false;    // realtime QoS (best-effort, KEEP_LAST 1) instead of lockstep's
  double timeout_s = 60.0;     // give up (exit 1) after this
  int domain = -1;             // -1: $TANDEM_DOMAIN_ID, else 0
  std::string ping_topic = "bench/ping";
  std::string pong_topic = "bench/pong";
};

[[noreturn]] inline void usage_exit(const char* prog, const std::string& error, bool bus) {
  std::FILE* out = error.empty() ? stdout : stderr;
  if (!error.empty()) std::fprintf(out, "%s: %s\n", prog, error.c_str());
  std::fprintf(out,
               "usage: %s --role ping|pong%s [--samples N] [--warmup N] [--best-effort] [--timeout-s S] "
               "[--domain D]\n"
               "  A ping-pong of tandem::PlantState (201 bytes of CDR) on loopback-only DDS with Tandem's\n"
               "  lockstep QoS (reliable, KEEP_LAST 64) or, with --best-effort, its realtime QoS\n"
               "  (best-effort, KEEP_LAST 1). Start the pong first; the ping prints one JSON object\n"
               "  with the round-trip statistics (microseconds) and exits. The domain is --domain,\n"
               "  else $TANDEM_DOMAIN_ID, else 0.\n",
               prog, bus ? " --dds fastdds|cyclonedds" : "");
  std::exit(error.empty() ? 0 : 2);
}

inline long parse_count(const char* prog, const std::string& flag, const char* value, bool bus) {
  char* end = nullptr;
  const long v = std::strtol(value, &end, 10);
  if (*value == '\0' || *end != '\0' || v < 0) usage_exit(prog, flag + " '" + value + "': expected a non-negative integer", bus);
  return v;
}

inline PingPongOptions parse_pingpong(int argc, char** argv, bool bus) {
  PingPongOptions o;
  const char* prog = argv[0];
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") usage_exit(prog, "", bus);
    if (arg == "--best-effort") {
      o.best_effort = true;
      continue;
    }
    if (i + 1 >= argc) usage_exit(prog, arg + " needs a value (or is unknown)", bus);
    const char* value = argv[++i];
    if (arg == "--role") {
      o.role = value;
    } else if (arg == "--dds" && bus) {
      o.dds = value;
    } else if (arg == "--samples") {
      o.samples = parse_count(prog, arg, value, bus);
    } else if (arg == "--warmup") {
      o.warmup = parse_count(prog, arg, value, bus);
    } else if (arg == "--domain") {
      o.domain = static_cast<int>(parse_count(prog, arg, value, bus));
    } else if (arg == "--timeout-s") {
      char* end = nullptr;
      o.timeout_s = std::strtod(value, &end);
      if (*end != '\0' || !(o.timeout_s > 0)) usage_exit(prog, arg + " '" + value + "': expected seconds > 0", bus);
    } else {
      usage_exit(prog, "unknown option '" + arg + "'", bus);
    }
  }
  if (o.role != "ping" && o.role != "pong") usage_exit(prog, "--role '" + o.role + "': expected ping or pong", bus);
  if (o.samples < 1) usage_exit(prog, "--samples must be at least 1", bus);
  if (o.domain < 0) {
    const char* env = std::getenv("TANDEM_DOMAIN_ID");
    o.domain = env && *env ? std::atoi(env) : 0;
  }
  if (o.domain > 232) usage_exit(prog, "domain " + std::to_string(o.domain) + ": expected 0..232", bus);
  return o;
}

/// The ping side's state, driven from the middleware's data callback.
class RoundTrips {
 public:
  explicit RoundTrips(const PingPongOptions& o) : warmup_(o.warmup), total_(o.warmup + o.samples) {
    rtt_ns_.reserve(static_cast<std::size_t>(o.samples));
  }

  /// The seq of the next ping to send at start (1), stamping its send time.
  uint64_t first() {
    sent_ns_.store(monotonic_ns());
    return 1;
  }

  /// Best-effort may lose a ping or its echo: after a stall the main thread sends the
  /// expected ping again (that round trip is timed from the resend and counted as lost).
  uint64_t resend() {
    ++lost_;
    sent_ns_.store(monotonic_ns());
    return expected_.load();
  }
  uint64_t progress() const { return expected_.load(); }

  /// An echo arrived; returns the seq of the next ping to write now (stamped), or 0 if there
  /// is none (a stale or duplicate echo, or the end).
  uint64_t on_echo(uint64_t seq) {
    const int64_t now = monotonic_ns();
    if (seq != expected_.load(std::memory_order_relaxed)) return 0;
    if (static_cast<long>(seq) > warmup_) rtt_ns_.push_back(now - sent_ns_.load());
    if (static_cast<long>(seq) >= total_) {
      std::lock_guard lock(mutex_);
      done_ = true;
      cv_.notify_all();
      return 0;
    }
    sent_ns_.store(monotonic_ns());
    expected_.store(seq + 1, std::memory_order_relaxed);
    return seq + 1;
  }

  /// Until the first echo: true if one arrived within `ms` (the start-up retries pings until
  /// both directions are matched).
  bool started() const { return expected_.load() > 1 || done(); }
  bool done() const {
    std::lock_guard lock(mutex_);
    return done_;
  }
  bool wait_done(double timeout_s) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [this] { return done_; });
  }

  /// One JSON object: quantiles of the round trip in microseconds, and 101 quantiles for a CDF.
  std::string json(const std::string& what, const std::string& qos) {
    std::vector<int64_t> v = rtt_ns_;
    std::sort(v.begin(), v.end());
    auto q = [&](double p) {
      if (v.empty()) return 0.0;
      const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
      return static_cast<double>(v[std::min(i, v.size() - 1)]) / 1000.0;
    };
    double sum = 0;
    for (int64_t x : v) sum += static_cast<double>(x);
    char head[512];
    std::snprintf(head, sizeof head,
                  "{\"what\": \"%s\", \"qos\": \"%s\", \"samples\": %zu, \"rtt_us\": {\"p50\": %.2f, \"p90\": %.2f, "
                  "\"p99\": %.2f, \"max\": %.2f, \"mean\": %.2f}, \"one_way_us_p50\": %.2f, \"resent\": %llu, "
                  "\"rtt_quantiles_us\": [",
                  what.c_str(), qos.c_str(), v.size(), q(0.5), q(0.9), q(0.99), q(1.0),
                  v.empty() ? 0.0 : sum / static_cast<double>(v.size()) / 1000.0, q(0.5) / 2,
                  static_cast<unsigned long long>(lost_.load()));
    std::string out = head;
    for (int i = 0; i <= 100; ++i) {
      char num[32];
      std::snprintf(num, sizeof num, "%s%.2f", i ? ", " : "", q(i / 100.0));
      out += num;
    }
    return out + "]}";
  }

 private:
  long warmup_, total_;
  std::atomic<uint64_t> expected_{1};
  std::atomic<int64_t> sent_ns_{0};
  std::atomic<uint64_t> lost_{0};
  std::vector<int64_t> rtt_ns_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
};

/// The ping's main thread: (re)send the first ping until an echo comes back (discovery may
/// match one direction before the other), then wait for the end. `send(seq)` writes a ping.
/// Returns the process exit code.
template <class Send>
int drive_ping(RoundTrips& trips, const PingPongOptions& o, Send send) {
  const int64_t give_up = monotonic_ns() + static_cast<int64_t>(o.timeout_s * 1e9);
  while (!trips.started()) {
    if (monotonic_ns() > give_up) {
      std::fprintf(stderr, "ping: no echo from a pong within %.0f s\n", o.timeout_s);
      return 1;
    }
    send(trips.first());
    for (int i = 0; i < 100 && !trips.started(); ++i) {
      timespec ts{0, 2'000'000};
      nanosleep(&ts, nullptr);
    }
  }
  uint64_t seen = trips.progress();
  while (!trips.wait_done(0.1)) {
    if (monotonic_ns() > give_up) {
      std::fprintf(stderr, "ping: round trips not finished within %.0f s\n", o.timeout_s);
      return 1;
    }
    const uint64_t now = trips.progress();
    // Best-effort: no echo for 100 ms is a lost sample. Reliable samples are never lost, a
    // stall there is the machine's (and a resend would only add a duplicate).
    if (now == seen && o.best_effort) send(trips.resend());
    seen = now;
  }
  send(0);   // seq 0 tells the pong to exit
  return 0;
}

inline void sleep_s(double s) {
  timespec ts{static_cast<time_t>(s), static_cast<long>((s - static_cast<double>(static_cast<time_t>(s))) * 1e9)};
  nanosleep(&ts, nullptr);
}

}  // namespace tandem::bench
