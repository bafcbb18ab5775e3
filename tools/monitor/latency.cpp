// `latency`: per-hop and end-to-end latency of the control chain from the messages' own
// header.stamp_ns (CLOCK_REALTIME at publication), joined by header.step. One host, one clock.
#include <cstdio>
#include <map>
#include <mutex>

#include "monitor.hpp"
#include "tandem/control/allocation.hpp"
#include "tandem/runtime/timing.hpp"
#include "tandem/runtime/topics.hpp"

namespace tandem::monitor {

namespace {

namespace topics = runtime::topics;

constexpr double kFirstStateWait_s = 30.0;

struct Hop {
  const char* name;
  const std::string* from;
  const std::string* to;
};

// The chain of docs/architecture.md. Keyed topics (ft_raw, rotor_cmd) and the allocation's
// per-UAV slices count when the last instance of the step was published: the stage after them needs all of them.
const Hop kHops[] = {
    {"force-bridge (ft_raw -> human_wrench)", &topics::ft_raw, &topics::human_wrench},
    {"admittance (human_wrench -> reference)", &topics::human_wrench, &topics::reference},
    {"position-ctrl (state -> setpoint)", &topics::state, &topics::setpoint},
    {"attitude-ctrl (setpoint -> wrench_cmd)", &topics::setpoint, &topics::wrench_cmd},
    {"allocator (wrench_cmd -> allocation)", &topics::wrench_cmd, &topics::allocation},
    {"agents (allocation -> rotor_cmd)", &topics::allocation, &topics::rotor_cmd},
    {"end to end (state -> rotor_cmd)", &topics::state, &topics::rotor_cmd},
};

class Stamps {
 public:
  void add(const std::string& topic, int64_t step, int64_t stamp_ns, int64_t reception_ns) {
    std::lock_guard lock(mutex_);
    auto& by_step = last_[topic];
    auto [it, fresh] = by_step.emplace(step, stamp_ns);
    if (!fresh) it->second = std::max(it->second, stamp_ns);
    // Bounded: a step older than 10000 steps will not be joined any more.
    while (by_step.size() > 10000) by_step.erase(by_step.begin());
    delivery_[topic].push_back(reception_ns - stamp_ns);
  }

  bool any(const std::string& topic) {
    std::lock_guard lock(mutex_);
    const auto it = last_.find(topic);
    return it != last_.end() && !it->second.empty();
  }

  Json summary(bool reset_delivery) {
    std::lock_guard lock(mutex_);
    Json out;
    Json hops = Json::array();
    for (const Hop& hop : kHops) {
      std::vector<int64_t> ns;
      const auto& from = last_[*hop.from];
      const auto& to = last_[*hop.to];
      for (const auto& [step, stamp] : to) {
        if (auto it = from.find(step); it != from.end()) ns.push_back(stamp - it->second);
      }
      hops.push_back(row(hop.name, ns));
    }
    out["hops"] = hops;
    Json delivery = Json::array();
    for (auto& [topic, ns] : delivery_) {
      delivery.push_back(row(topic, ns));
      if (reset_delivery) ns.clear();
    }
    out["delivery"] = delivery;
    if (reset_delivery) last_.clear();
    return out;
  }

 private:
  static Json row(const std::string& name, const std::vector<int64_t>& ns) {
    const auto s = runtime::summarize_latencies(ns);
    return Json{{"name", name}, {"samples", s.samples}, {"p50_us", s.p50_us}, {"p99_us", s.p99_us},
                {"max_us", s.max_us}, {"mean_us", s.mean_us}};
  }
  std::mutex mutex_;
  std::map<std::string, std::map<int64_t, int64_t>> last_;
  std::map<std::string, std::vector<int64_t>> delivery_;
};

// `as`: the name the samples count under (the allocation's slices under the allocation's).
template <class T>
std::shared_ptr<void> listen(Session& session, const std::string& topic, Stamps& stamps, const std::string& as = {}) {
  auto r = std::make_shared<bus::Reader<T>>(session.participant().reader<T>(topic, reader_qos()));
  r->on_sample([&stamps, name = as.empty() ? topic : as](const T& s, const bus::SampleInfo& info) {
    stamps.add(name, s.header.step, s.header.stamp_ns, info.reception_ns);
  });
  return r;
}

void print(const Json& s) {
  std::printf("%-42s %8s %10s %10s %10s\n", "HOP", "SAMPLES", "P50_US", "P99_US", "MAX_US");
  for (const auto& h : s["hops"]) {
    std::printf("%-42s %8zu %10.1f %10.1f %10.1f\n", h["name"].get<std::string>().c_str(), h["samples"].get<std::size_t>(),
                h["p50_us"].get<double>(), h["p99_us"].get<double>(), h["max_us"].get<double>());
  }
  std::printf("%-42s %8s %10s %10s %10s\n", "DELIVERY (publication -> monitor)", "SAMPLES", "P50_US", "P99_US", "MAX_US");
  for (const auto& h : s["delivery"]) {
    std::printf("%-42s %8zu %10.1f %10.1f %10.1f\n", h["name"].get<std::string>().c_str(), h["samples"].get<std::size_t>(),
                h["p50_us"].get<double>(), h["p99_us"].get<double>(), h["max_us"].get<double>());
  }
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int run_latency(Session& session, const Options& options, const LatencyOptions& latency) {
  session.wait_while_a_system_starts(std::chrono::seconds(30));
  using namespace std::chrono;
  Stamps stamps;
  std::vector<std::shared_ptr<void>> readers;
  readers.push_back(listen<msg::FtRaw>(session, topics::ft_raw, stamps));
  readers.push_back(listen<msg::HumanWrench>(session, topics::human_wrench, stamps));
  readers.push_back(listen<msg::Reference>(session, topics::reference, stamps));
  readers.push_back(listen<msg::PlantState>(session, topics::state, stamps));
  readers.push_back(listen<msg::AttitudeSetpoint>(session, topics::setpoint, stamps));
  readers.push_back(listen<msg::WrenchCmd>(session, topics::wrench_cmd, stamps));
  // Every UAV's slice there may be (the monitor does not know N).
  for (int uav = 1; uav <= control::kMaxUavs; ++uav) {
    readers.push_back(listen<msg::Allocation>(session, topics::allocation_slice(uav), stamps, topics::allocation));
  }
  readers.push_back(listen<msg::RotorCmd>(session, topics::rotor_cmd, stamps));

  // The window opens with the first plant state: a system just brought up (tandem up returns
  // once its services run) may take seconds to discover the monitor or to begin its lockstep,
  // and a 2 s window from the readers' creation then held one step of it.
  const auto waiting_since = steady_clock::now();
  while (!stamps.any(topics::state)) {
    if (steady_clock::now() - waiting_since > duration<double>(kFirstStateWait_s)) {
      throw MonitorError("no " + topics::state + " sample within " + std::to_string(static_cast<int>(kFirstStateWait_s)) +
                         " s on domain " + std::to_string(session.domain()) + ": is a system running there?");
    }
    if (!session.sleep_for(milliseconds(10))) return 0;
  }
  const auto start = steady_clock::now();
  const bool rolling = latency.duration_s <= 0;
  for (;;) {
    nanoseconds wait = duration_cast<nanoseconds>(duration<double>(latency.window_s));
    if (!rolling) {
      wait = std::min(wait, duration_cast<nanoseconds>(duration<double>(latency.duration_s) - (steady_clock::now() - start)));
    }
    const bool more = session.sleep_for(wait);
    if (rolling && !options.json) print(stamps.summary(true));
    if (!more || (!rolling && steady_clock::now() - start >= duration<double>(latency.duration_s))) break;
  }
  readers.clear();
  if (rolling && !options.json) return 0;
  Json s = stamps.summary(false);
  // A monitor the chain starves receives little of it (docs/monitoring.md: --mode lockstep).
  s["monitor_scheduling"] = session.scheduling();
  if (options.json) {
    std::printf("%s\n", s.dump(2).c_str());
  } else {
    print(s);
  }
  return 0;
}

}  // namespace tandem::monitor
