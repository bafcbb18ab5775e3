// tandem-monitor: a vendor-neutral view of a running Tandem system (docs/monitoring.md), built
// on DDS built-in discovery and on the project's own message types.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "tandem/bus/bus.hpp"
#include "tandem/msg/messages.hpp"

namespace tandem::monitor {

using Json = nlohmann::ordered_json;

/// A user-facing failure (exit code 1): printed as "tandem-monitor: <message>".
class MonitorError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Options {
  std::optional<std::string> dds;
  int domain = -1;                       // -1: $TANDEM_DOMAIN_ID, else 0
  std::string network_profile = "localhost";
  std::string dds_profile_file;
  bool json = false;
  // How the monitor itself is scheduled (config/scheduling.yaml, kinds monitor and
  // monitor-lockstep): a lockstep chain keeps every core busy at SCHED_FIFO, and a monitor
  // below it receives next to nothing of it.
  std::string mode = "realtime";         // the system's mode: realtime or lockstep
  std::optional<std::string> sched_policy;
  std::optional<int> sched_priority;
  std::string sched_config_file;
};

/// The monitor's participant and its stop flag (SIGINT/SIGTERM).
class Session {
 public:
  /// Schedules the process (before the participant, whose threads inherit it), then creates
  /// the participant.
  explicit Session(const Options& options);
  bus::Participant& participant() { return *participant_; }
  /// How the kernel schedules the monitor, read back ("SCHED_FIFO priority 50, ...").
  const std::string& scheduling() const { return scheduling_; }
  int domain() const { return domain_; }
  bool stopped() const;
  /// Sleeps up to `d`; false if a stop was requested meanwhile.
  bool sleep_for(std::chrono::nanoseconds d) const;
  /// The type name the writers of `topic` announce, waiting for one up to `timeout`. Throws
  /// MonitorError if none appears or if the writers disagree.
  std::string topic_type(const std::string& topic, std::chrono::nanoseconds timeout);
  /// The topics `name` stands for, of one type: the topic itself when a writer announces it,
  /// else every topic under it that writers announce (tandem/allocation: its per-UAV slices
  /// tandem/allocation/uav<i>). Waits up to `timeout` for the first; throws MonitorError like
  /// topic_type().
  struct Stream {
    std::vector<std::string> topics;
    std::string type;
  };
  Stream stream(const std::string& name, std::chrono::nanoseconds timeout);
  /// Before the monitor reads the chain's topics: while a Tandem system on the domain is still
  /// starting (heartbeats seen, the plant not yet running), waits until the plant runs, up to
  /// `timeout`. A stage that waits for its consumers counts matched readers, and a monitor's
  /// reader matched first made the force bridge publish step 0 before the admittance had
  /// matched it: the lockstep chain then waited for that step forever (0 steps flown). Returns
  /// at once on a running system, and after half a second on a domain without heartbeats.
  void wait_while_a_system_starts(std::chrono::nanoseconds timeout);

 private:
  int domain_;
  std::string scheduling_;
  std::optional<bus::Participant> participant_;
};

/// Calls f(T{}) for the tandem::msg type whose DDS type name is `type_name`; false if none.
template <class F>
bool with_message_type(const std::string& type_name, F&& f) {
  bool found = false;
  std::apply(
      [&](auto... sample) {
        ((!found && type_name == decltype(sample)::kTypeName ? (f(sample), found = true) : false), ...);
      },
      msg::AllMessages{});
  return found;
}

/// Every field of a message, in IDL order, as JSON (arrays as arrays, nested structs as objects).
template <class F>
Json field_json(const F& f) {
  if constexpr (std::is_same_v<F, bool> || std::is_same_v<F, std::string>) {
    return f;
  } else if constexpr (std::is_arithmetic_v<F>) {
    return f;
  } else if constexpr (requires { std::tuple_size<F>::value; }) {
    Json a = Json::array();
    for (const auto& e : f) a.push_back(field_json(e));
    return a;
  } else {
    Json o = Json::object();
    f.visit([&](const char* name, const auto& field) { o[name] = field_json(field); });
    return o;
  }
}

/// A person's live push on tandem/human_force_cmd (`push`, and the Foxglove bridge's Teleop):
/// the writer with the topic's QoS, made at once so that a plant matches it before the first
/// push (a volatile writer's samples before the match reach nobody), and stamped commands.
class PushWriter {
 public:
  explicit PushWriter(bus::Participant& participant);
  void write(const std::array<double, 3>& force_n, double hold_s, const std::string& source);
  /// A reader (the plant of a realtime run) takes the pushes.
  bool taken() const { return writer_.status().matched_readers > 0; }
  uint64_t written() const { return seq_; }

 private:
  bus::Writer<msg::HumanForceCmd> writer_;
  uint64_t seq_ = 0;
};

/// One line: `key=value` pairs, nested keys dotted, doubles with 6 significant digits.
std::string one_line(const Json& sample);
/// A YAML mapping (block style, indented by `indent` spaces).
std::string yaml(const Json& sample, int indent = 0);

/// The QoS the monitor's readers use: best-effort matches reliable and best-effort writers,
/// volatile matches every durability; a deep history so that a slow terminal loses nothing.
bus::Qos reader_qos(int depth = 64);

// The subcommands (each returns the exit code).
struct ListOptions {
  double wait_s = 2.0;
  bool all = false;                      // include the monitor's own participant
};
int run_list(Session& session, const Options& options, const ListOptions& list);

struct HzOptions {
  std::string topic;
  double duration_s = 0.0;               // 0: until Ctrl-C, one line per window
  double window_s = 1.0;
  double timeout_s = 10.0;               // for the topic to appear and its first sample
};
int run_hz(Session& session, const Options& options, const HzOptions& hz);

struct EchoOptions {
  std::string topic;
  std::string format = "line";           // line, yaml, json
  long count = 0;                        // 0: until Ctrl-C
  double timeout_s = 10.0;
  std::string field;                     // dotted path: print only this field
};
int run_echo(Session& session, const Options& options, const EchoOptions& echo);

struct LatencyOptions {
  double duration_s = 0.0;               // 0: until Ctrl-C, a table per window
  double window_s = 2.0;
};
int run_latency(Session& session, const Options& options, const LatencyOptions& latency);

struct HealthOptions {
  bool plain = false;                    // lines instead of a table redrawn in place
  double period_s = 0.5;
  double duration_s = 0.0;               // 0: until Ctrl-C
  double stale_after_s = 1.0;            // a heartbeat older than this is flagged
};
int run_health(Session& session, const Options& options, const HealthOptions& health);

struct FoxgloveOptions {
  std::string listen = "127.0.0.1";      // loopback unless asked otherwise
  int port = 8765;                       // 0: any free port (printed)
  std::string params_file;               // the run's parameters, for the scene's geometry
  std::vector<std::string> sets;         // --set overrides, as the services take them
  double teleop_force_n = 4.0;           // a Twist's push per unit of linear x, y, z
  double teleop_hold_s = 0.5;            // how long a Twist's push holds
};
int run_foxglove(Session& session, const Options& options, const FoxgloveOptions& foxglove);

struct PushOptions {
  double force_n = 4.0;                  // the force a key pushes with
  double step_n = 0.5;                   // +/- change it by this much
  double max_force_n = 20.0;
  double hold_s = 0.6;                   // a push lasts this long after its key's last press
  double rate_hz = 50.0;                 // commands per second while pushing
  double duration_s = 0.0;               // 0: until q or Ctrl-C
};
int run_push(Session& session, const Options& options, const PushOptions& push);

}  // namespace tandem::monitor
