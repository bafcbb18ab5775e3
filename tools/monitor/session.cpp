// The monitor's participant, its stop flag, and the text forms of a sample.
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include "monitor.hpp"
#include "tandem/config/config.hpp"
#include "tandem/runtime/scheduling.hpp"
#include "tandem/runtime/topics.hpp"

namespace tandem::monitor {

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

std::string number_text(const Json& v, int digits) {
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (std::isnan(d)) return "nan";
    if (std::isinf(d)) return d > 0 ? "inf" : "-inf";
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.*g", digits, d);
    return buf;
  }
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string inline_value(const Json& v, int digits) {
  if (v.is_array()) {
    std::string out = "[";
    for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + inline_value(v[i], digits);
    return out + "]";
  }
  if (v.is_string()) return Json(v.get<std::string>()).dump();  // quoted, escaped
  return number_text(v, digits);
}

void flatten(const Json& v, const std::string& prefix, std::string& out) {
  for (const auto& [key, value] : v.items()) {
    const std::string name = prefix.empty() ? key : prefix + "." + key;
    if (value.is_object()) {
      flatten(value, name, out);
    } else {
      out += (out.empty() ? "" : " ") + name + "=" + inline_value(value, 6);
    }
  }
}

}  // namespace

std::string one_line(const Json& sample) {
  std::string out;
  flatten(sample, "", out);
  return out;
}

std::string yaml(const Json& sample, int indent) {
  std::string out;
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  for (const auto& [key, value] : sample.items()) {
    if (value.is_object()) {
      out += pad + key + ":\n" + yaml(value, indent + 2);
    } else {
      // Flow style for arrays: a 3-vector stays on one line; 17 digits round-trip a double.
      out += pad + key + ": " + inline_value(value, 17) + "\n";
    }
  }
  return out;
}

PushWriter::PushWriter(bus::Participant& participant)
    : writer_(participant.writer<msg::HumanForceCmd>(
          runtime::topics::human_force_cmd,
          runtime::qos_for(runtime::topics::human_force_cmd, runtime::Mode::realtime, 0.0))) {}

void PushWriter::write(const std::array<double, 3>& force_n, double hold_s, const std::string& source) {
  msg::HumanForceCmd c;
  c.header.seq = ++seq_;
  c.header.stamp_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  c.force_n = force_n;
  c.hold_s = hold_s;
  c.source = source;
  writer_.write(c);
}

bus::Qos reader_qos(int depth) {
  bus::Qos q;
  q.reliability = bus::Reliability::best_effort;
  q.durability = bus::Durability::volatile_;
  q.history_depth = depth;
  return q;
}

namespace {

// The plan's entry for the monitor in the system's mode; what the system refuses is one
// warning line and a normal run, as for a service.
std::string schedule(const Options& options) {
  if (options.mode != "realtime" && options.mode != "lockstep") {
    throw MonitorError("--mode '" + options.mode + "': expected realtime or lockstep");
  }
  try {
    const config::SchedulingConfig plan = config::load_scheduling(
        options.sched_config_file.empty() ? std::nullopt
                                          : std::optional<std::filesystem::path>(options.sched_config_file));
    runtime::SchedulingRequest request = runtime::scheduling_request(
        plan, options.mode == "lockstep" ? "monitor-lockstep" : "monitor", options.sched_policy,
        options.sched_priority, std::nullopt);
    // An observer on no deadline: its memory need not be locked.
    request.lock_memory = false;
    request.prefault_heap_bytes = 0;
    const runtime::SchedulingOutcome outcome = runtime::apply_scheduling(request);
    for (const std::string& warning : outcome.warnings) std::fprintf(stderr, "tandem-monitor: warning: %s\n", warning.c_str());
    return outcome.describe();
  } catch (const std::invalid_argument& e) {
    throw MonitorError(e.what());
  } catch (const config::ConfigError& e) {
    throw MonitorError(e.what());
  }
}

}  // namespace

Session::Session(const Options& options) {
  domain_ = options.domain >= 0 ? options.domain : bus::resolve_domain_id(0);
  if (domain_ > 232) {
    throw MonitorError("--domain " + std::to_string(domain_) + ": expected a DDS domain id in 0..232");
  }
  const bus::Vendor vendor = bus::resolve_vendor(options.dds);
  scheduling_ = schedule(options);
  bus::ParticipantConfig pc;
  pc.domain_id = domain_;
  pc.name = "tandem-monitor";
  pc.network_profile = options.network_profile;
  pc.profile_file = options.dds_profile_file;
  pc.track_discovery = true;
  participant_.emplace(bus::Participant::create(vendor, pc));
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

bool Session::stopped() const { return g_stop.load(); }

bool Session::sleep_for(std::chrono::nanoseconds d) const {
  const auto until = std::chrono::steady_clock::now() + d;
  while (!stopped()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= until) return true;
    std::this_thread::sleep_for(std::min<std::chrono::nanoseconds>(until - now, std::chrono::milliseconds(50)));
  }
  return false;
}

void Session::wait_while_a_system_starts(std::chrono::nanoseconds timeout) {
  using Clock = std::chrono::steady_clock;
  // Five heartbeat periods (every service publishes its heartbeat at 10 Hz).
  constexpr auto kNoHeartbeat = std::chrono::milliseconds(500);
  auto reader = participant().reader<msg::Heartbeat>(runtime::topics::heartbeat, reader_qos(64));
  std::map<std::string, std::uint8_t> states;
  const auto begin = Clock::now();
  while (Clock::now() - begin < timeout) {
    msg::Heartbeat hb;
    while (reader.take(hb)) states[hb.service] = hb.state;
    const auto plant = states.find("plant");
    if (plant != states.end() && plant->second >= msg::to_value(msg::ServiceState::running)) return;
    if (states.empty() && Clock::now() - begin > kNoHeartbeat) return;
    if (!sleep_for(std::chrono::milliseconds(20))) return;
  }
  std::fprintf(stderr, "tandem monitor: the system on domain %d has not begun to fly after %.0f s; reading it anyway\n",
               domain_, std::chrono::duration<double>(timeout).count());
}

std::string Session::topic_type(const std::string& topic, std::chrono::nanoseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    std::set<std::string> types;
    for (const auto& e : participant_->discovery().endpoints) {
      if (e.topic == topic && e.kind == bus::EndpointKind::writer) types.insert(e.type_name);
    }
    if (types.size() == 1) return *types.begin();
    if (types.size() > 1) {
      std::string all;
      for (const auto& t : types) all += (all.empty() ? "" : ", ") + t;
      throw MonitorError("topic '" + topic + "' has writers of several types (" + all + "): expected one");
    }
    if (std::chrono::steady_clock::now() >= until || !sleep_for(std::chrono::milliseconds(100))) break;
  }
  throw MonitorError("no writer of topic '" + topic + "' discovered on domain " + std::to_string(domain_) +
                     " (see 'tandem monitor list' for the topics there are)");
}

Session::Stream Session::stream(const std::string& name, std::chrono::nanoseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  const std::string prefix = name + "/";
  std::optional<std::chrono::steady_clock::time_point> settle_until;
  for (;;) {
    std::map<std::string, std::set<std::string>> under;   // topic -> writer types
    bool exact = false;
    for (const auto& e : participant_->discovery().endpoints) {
      if (e.kind != bus::EndpointKind::writer) continue;
      if (e.topic == name) exact = true;
      if (e.topic.compare(0, prefix.size(), prefix) == 0) under[e.topic].insert(e.type_name);
    }
    if (exact) return {{name}, topic_type(name, timeout)};
    const auto now = std::chrono::steady_clock::now();
    // The topics under the name come from one writer each, discovered one after the other:
    // a moment more for the rest once the first is there.
    if (!under.empty() && !settle_until) settle_until = now + std::chrono::milliseconds(300);
    if (settle_until && now >= *settle_until) {
      std::set<std::string> types;
      Stream out;
      for (const auto& [topic, t] : under) {
        out.topics.push_back(topic);
        types.insert(t.begin(), t.end());
      }
      if (types.size() > 1) {
        std::string all;
        for (const auto& t : types) all += (all.empty() ? "" : ", ") + t;
        throw MonitorError("the topics under '" + name + "' have writers of several types (" + all + "): name one of them");
      }
      out.type = *types.begin();
      return out;
    }
    if ((!settle_until && now >= until) || !sleep_for(std::chrono::milliseconds(50))) break;
  }
  throw MonitorError("no writer of topic '" + name + "' (or of a topic under it) discovered on domain " +
                     std::to_string(domain_) + " (see 'tandem monitor list' for the topics there are)");
}

}  // namespace tandem::monitor
