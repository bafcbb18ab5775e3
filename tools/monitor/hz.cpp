// `hz TOPIC`: the rate samples arrive at and the jitter of their inter-arrival times.
#include <cmath>
#include <cstdio>
#include <mutex>
#include <vector>

#include "monitor.hpp"

namespace tandem::monitor {

namespace {

struct Arrival {
  int64_t reception_ns;
  int64_t source_ns;
  uint64_t seq;       // header.seq, 0 if the type has no header
  int64_t step;       // header.step
};

Json statistics(const std::vector<Arrival>& a, bool keyed) {
  Json j;
  j["samples"] = a.size();
  if (a.size() < 2) return j;
  const double span_s = static_cast<double>(a.back().reception_ns - a.front().reception_ns) * 1e-9;
  const double source_span_s = static_cast<double>(a.back().source_ns - a.front().source_ns) * 1e-9;
  double sum = 0, sum2 = 0, lo = INFINITY, hi = 0;
  for (std::size_t i = 1; i < a.size(); ++i) {
    const double d = static_cast<double>(a[i].reception_ns - a[i - 1].reception_ns) * 1e-6;  // ms
    sum += d;
    sum2 += d * d;
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  const double n = static_cast<double>(a.size() - 1);
  const double mean = sum / n;
  j["window_s"] = span_s;
  j["rate_hz"] = span_s > 0 ? n / span_s : 0.0;
  // The writer's own clock: the rate it published at, free of the monitor's scheduling.
  j["source_rate_hz"] = source_span_s > 0 ? n / source_span_s : 0.0;
  j["period_mean_ms"] = mean;
  j["jitter_stddev_ms"] = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
  j["period_min_ms"] = lo;
  j["period_max_ms"] = hi;
  // Missing sequence numbers: only meaningful for one writer of an unkeyed topic.
  if (!keyed && a.front().seq > 0) {
    uint64_t lost = 0;
    for (std::size_t i = 1; i < a.size(); ++i) {
      if (a[i].seq > a[i - 1].seq + 1) lost += a[i].seq - a[i - 1].seq - 1;
    }
    j["lost"] = lost;
    // The writer's own step counter over the same samples: for the state topic, the rate the
    // plant really stepped at (in realtime it falls behind the configured rate when the
    // machine cannot keep up, and catches up after).
    j["first_step"] = a.front().step;
    j["last_step"] = a.back().step;
    j["step_rate_hz"] = source_span_s > 0 ? static_cast<double>(a.back().step - a.front().step) / source_span_s : 0.0;
  }
  return j;
}

void print_line(const std::string& topic, const Json& s) {
  if (s["samples"].get<std::size_t>() < 2) {
    std::printf("%s: no samples\n", topic.c_str());
  } else {
    std::printf("%s: rate %.1f Hz (source %.1f Hz) period mean %.3f ms jitter sd %.3f ms min %.3f max %.3f ms "
                "samples %zu%s\n",
                topic.c_str(), s["rate_hz"].get<double>(), s["source_rate_hz"].get<double>(),
                s["period_mean_ms"].get<double>(), s["jitter_stddev_ms"].get<double>(), s["period_min_ms"].get<double>(),
                s["period_max_ms"].get<double>(), s["samples"].get<std::size_t>(),
                s.contains("lost") ? (" lost " + std::to_string(s["lost"].get<uint64_t>())).c_str() : "");
  }
  std::fflush(stdout);
}

}  // namespace

int run_hz(Session& session, const Options& options, const HzOptions& hz) {
  session.wait_while_a_system_starts(std::chrono::seconds(30));
  using namespace std::chrono;
  const auto timeout = duration_cast<nanoseconds>(duration<double>(hz.timeout_s));
  // A name with topics under it (tandem/allocation) counts them all.
  const Session::Stream stream = session.stream(hz.topic, timeout);
  const std::string& type = stream.type;

  std::mutex mutex;
  std::vector<Arrival> all, window;
  bool keyed = false;
  std::vector<std::shared_ptr<void>> readers;
  const bool known = with_message_type(type, [&](auto sample) {
    using T = decltype(sample);
    keyed = T::kKeyed;
    for (const std::string& topic : stream.topics) {
      auto r = std::make_shared<bus::Reader<T>>(session.participant().reader<T>(topic, reader_qos()));
      r->on_sample([&](const T& s, const bus::SampleInfo& info) {
        uint64_t seq = 0;
        int64_t step = 0;
        if constexpr (requires { s.header.seq; }) {
          seq = s.header.seq;
          step = s.header.step;
        }
        std::lock_guard lock(mutex);
        all.push_back({info.reception_ns, info.source_timestamp_ns, seq, step});
        window.push_back(all.back());
      });
      readers.push_back(r);
    }
  });
  if (!known) throw MonitorError("topic '" + hz.topic + "' has type " + type + ", which is not a Tandem message type");

  // The clock starts with the first sample, so a system still starting does not count.
  const auto first_deadline = steady_clock::now() + timeout;
  for (;;) {
    {
      std::lock_guard lock(mutex);
      if (!all.empty()) break;
    }
    if (steady_clock::now() >= first_deadline) {
      throw MonitorError("no sample on topic '" + hz.topic + "' within " + std::to_string(hz.timeout_s) + " s");
    }
    if (!session.sleep_for(milliseconds(20))) return 130;
  }
  const auto start = steady_clock::now();
  const auto window_len = duration_cast<nanoseconds>(duration<double>(hz.window_s));
  for (;;) {
    nanoseconds wait = window_len;
    if (hz.duration_s > 0) {
      wait = std::min(wait, duration_cast<nanoseconds>(duration<double>(hz.duration_s) - (steady_clock::now() - start)));
    }
    const bool more = session.sleep_for(wait);
    const bool done = hz.duration_s > 0 && steady_clock::now() - start >= duration<double>(hz.duration_s);
    if (!options.json && hz.duration_s <= 0) {
      std::vector<Arrival> w;
      {
        std::lock_guard lock(mutex);
        w.swap(window);
      }
      print_line(hz.topic, statistics(w, keyed));
    }
    if (!more || done) break;
  }
  readers.clear();  // no more callbacks
  Json s = statistics(all, keyed);
  s["topic"] = hz.topic;
  s["type"] = type;
  if (options.json) {
    std::printf("%s\n", s.dump(2).c_str());
  } else {
    std::printf("total ");
    print_line(hz.topic, s);
  }
  return 0;
}

}  // namespace tandem::monitor
