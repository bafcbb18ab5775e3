// `health`: every service's heartbeat (state, mode, counters) and failsafe transitions, as a
// table redrawn in place on a terminal, or as plain lines for scripts.
#include <unistd.h>

#include <cstdio>
#include <map>
#include <mutex>

#include "monitor.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/topics.hpp"

namespace tandem::monitor {

namespace {

std::string state_text(uint8_t state) {
  const auto known = msg::enum_from_value<msg::ServiceState>(state);
  return known ? std::string(msg::to_string(*known)) : "unknown (" + std::to_string(state) + ")";
}

struct Row {
  msg::Heartbeat heartbeat;
  int64_t received_ns = 0;
  std::optional<msg::FailsafeStatus> last_transition;
  uint64_t transitions = 0;
};

Json snapshot(std::map<std::string, Row>& rows, double stale_after_s) {
  const int64_t now = runtime::wall_clock_ns();
  Json services = Json::array();
  for (const auto& [name, r] : rows) {
    const double age_s = r.received_ns ? static_cast<double>(now - r.received_ns) * 1e-9 : -1.0;
    Json j;
    j["service"] = name;
    j["pid"] = r.heartbeat.pid;
    j["vendor"] = r.heartbeat.vendor;
    j["state"] = r.received_ns ? state_text(r.heartbeat.state) : "-";
    j["mode"] = r.heartbeat.mode;
    j["heartbeat_age_s"] = age_s;
    j["stale"] = age_s < 0 || age_s > stale_after_s;
    j["samples_in"] = r.heartbeat.samples_in;
    j["samples_out"] = r.heartbeat.samples_out;
    j["samples_rejected"] = r.heartbeat.samples_rejected;
    j["detail"] = r.heartbeat.detail;
    j["failsafe_transitions"] = r.transitions;
    if (r.last_transition) {
      const auto& t = *r.last_transition;
      j["failsafe"] = Json{{"step", t.header.step}, {"t_s", t.t_s}, {"input", t.input}, {"from", t.from_mode},
                           {"to", t.to_mode}, {"reason", t.reason}};
    } else {
      j["failsafe"] = nullptr;
    }
    services.push_back(std::move(j));
  }
  return services;
}

std::string table(const Json& services) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-14s %8s %-10s %-9s %-10s %6s %10s %10s %8s  %s\n", "SERVICE", "PID", "VENDOR",
                "STATE", "MODE", "AGE_S", "IN", "OUT", "REJECTED", "FAILSAFE / DETAIL");
  out += line;
  for (const auto& s : services) {
    std::string last = "-";
    if (!s["failsafe"].is_null()) {
      const auto& f = s["failsafe"];
      last = f["from"].get<std::string>() + "->" + f["to"].get<std::string>() + " (" + f["input"].get<std::string>() +
             ": " + f["reason"].get<std::string>() + ")";
    }
    const std::string detail = s["detail"].get<std::string>();
    if (!detail.empty()) last += "  " + detail;
    char age[16];
    const double age_s = s["heartbeat_age_s"].get<double>();
    if (age_s < 0) {
      std::snprintf(age, sizeof age, "%6s", "-");
    } else {
      std::snprintf(age, sizeof age, "%6.2f", age_s);
    }
    std::snprintf(line, sizeof line, "%-14s %8u %-10s %-9s %-10s %s%s %10llu %10llu %8llu  %s\n",
                  s["service"].get<std::string>().c_str(), s["pid"].get<unsigned>(), s["vendor"].get<std::string>().c_str(),
                  s["state"].get<std::string>().c_str(), s["mode"].get<std::string>().c_str(),
                  age, s["stale"].get<bool>() ? "!" : " ",
                  static_cast<unsigned long long>(s["samples_in"].get<uint64_t>()),
                  static_cast<unsigned long long>(s["samples_out"].get<uint64_t>()),
                  static_cast<unsigned long long>(s["samples_rejected"].get<uint64_t>()), last.c_str());
    out += line;
  }
  return out;
}

}  // namespace

int run_health(Session& session, const Options& options, const HealthOptions& health) {
  using namespace std::chrono;
  std::mutex mutex;
  std::map<std::string, Row> rows;
  std::vector<std::string> events;   // failsafe transitions not printed yet (plain mode)

  bus::Qos hb_qos = reader_qos(1);    // KEEP_LAST 1 per service: only the newest heartbeat matters
  auto heartbeats = session.participant().reader<msg::Heartbeat>(runtime::topics::heartbeat, hb_qos);
  // Reliable, as the writers are: a transition must not be missed.
  bus::Qos st_qos = reader_qos(64);
  st_qos.reliability = bus::Reliability::reliable;
  auto statuses = session.participant().reader<msg::FailsafeStatus>(runtime::topics::status, st_qos);
  heartbeats.on_sample([&](const msg::Heartbeat& hb, const bus::SampleInfo& info) {
    std::lock_guard lock(mutex);
    auto& r = rows[hb.service];
    r.heartbeat = hb;
    r.received_ns = info.reception_ns;
  });
  statuses.on_sample([&](const msg::FailsafeStatus& st, const bus::SampleInfo&) {
    std::lock_guard lock(mutex);
    auto& r = rows[st.service];
    r.last_transition = st;
    ++r.transitions;
    events.push_back(one_line(field_json(st)));
  });

  const bool live = !health.plain && !options.json && isatty(STDOUT_FILENO);
  const auto start = steady_clock::now();
  const auto period = duration_cast<nanoseconds>(duration<double>(health.period_s));
  if (live) std::printf("\x1b[?25l");   // hide the cursor while redrawing
  for (;;) {
    const bool more = session.sleep_for(period);
    // Services that discovery knows but whose heartbeat has not arrived show up too (state -,
    // stale): a service that announces itself but does not beat is what this table is for.
    std::vector<std::string> discovered;
    for (const auto& p : session.participant().discovery().participants) {
      const std::string prefix = "tandem;name=";
      if (p.local || p.user_data.rfind(prefix, 0) != 0) continue;
      discovered.push_back(p.user_data.substr(prefix.size(), p.user_data.find(';', prefix.size()) - prefix.size()));
    }
    Json services;
    std::vector<std::string> new_events;
    {
      std::lock_guard lock(mutex);
      for (const auto& name : discovered) {
        if (!name.empty() && !rows.count(name)) rows[name].heartbeat.service = name;
      }
      services = snapshot(rows, health.stale_after_s);
      new_events.swap(events);
    }
    const bool done = !more || (health.duration_s > 0 && steady_clock::now() - start >= duration<double>(health.duration_s));
    if (options.json) {
      // One JSON document per refresh (JSON lines); with --duration-s only the last.
      if (health.duration_s <= 0 || done) std::printf("%s\n", Json{{"services", services}}.dump().c_str());
    } else if (live) {
      // Home, then clear to the end: the table replaces itself without scrolling.
      std::printf("\x1b[H\x1b[J%s", table(services).c_str());
    } else {
      for (const auto& e : new_events) std::printf("failsafe %s\n", e.c_str());
      std::printf("%s\n", table(services).c_str());
    }
    std::fflush(stdout);
    if (done) break;
  }
  if (live) std::printf("\x1b[?25h");
  std::fflush(stdout);
  return 0;
}

}  // namespace tandem::monitor
