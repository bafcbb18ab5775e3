#include "tandem/runtime/topics.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>

namespace tandem::runtime {

namespace {
bus::Qos qos_for_kind(const std::string& topic, Mode mode, double rate_hz);
}

Mode parse_mode(const std::string& text) {
  if (text == "lockstep") return Mode::lockstep;
  if (text == "realtime") return Mode::realtime;
  throw std::invalid_argument("mode '" + text + "': expected lockstep or realtime");
}

const char* to_string(Mode mode) { return mode == Mode::lockstep ? "lockstep" : "realtime"; }

namespace {
std::atomic<bool> g_standby_ownership{false};
}

void use_standby_ownership(bool on) { g_standby_ownership.store(on); }
bool standby_ownership() { return g_standby_ownership.load(); }

namespace topics {
namespace {
const std::string& slice_prefix() {
  static const std::string prefix = allocation + "/uav";
  return prefix;
}
}  // namespace

std::string allocation_slice(int uav_id) {
  if (uav_id < 1) throw std::invalid_argument("allocation slice of UAV " + std::to_string(uav_id) + ": expected a UAV id 1..N");
  return slice_prefix() + std::to_string(uav_id);
}

bool is_allocation_slice(const std::string& topic) {
  const std::string& prefix = slice_prefix();
  if (topic.size() <= prefix.size() || topic.compare(0, prefix.size(), prefix) != 0) return false;
  return std::all_of(topic.begin() + static_cast<std::ptrdiff_t>(prefix.size()), topic.end(),
                     [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace topics

bool is_standby_topic(const std::string& topic) {
  return topic == topics::setpoint || topic == topics::wrench_cmd || topics::is_allocation_slice(topic) ||
         topic == topics::position_ctrl_state;
}

bus::Qos standby_writer_qos(bus::Qos qos, double liveliness_lease_ms, int32_t strength) {
  qos.liveliness_lease = std::chrono::duration_cast<bus::Duration>(std::chrono::duration<double, std::milli>(liveliness_lease_ms));
  qos.ownership_strength = strength;
  return qos;
}

bus::Qos qos_for(const std::string& topic, Mode mode, double rate_hz) {
  bus::Qos q = qos_for_kind(topic, mode, rate_hz);
  // Ownership must be the same on every endpoint of a topic (DDS does not match EXCLUSIVE with
  // SHARED): the whole system runs with hot standby on or off. Off by default: Fast DDS 2.9
  // readers misbehave with EXCLUSIVE ownership and short leases (docs/failsafe.md).
  if (standby_ownership() && is_standby_topic(topic)) q.ownership = bus::Ownership::exclusive;
  return q;
}

namespace {
bus::Qos qos_for_kind(const std::string& topic, Mode mode, double rate_hz) {
  bus::Qos q;
  if (topic == topics::heartbeat) {
    q.reliability = bus::Reliability::reliable;
    q.history_depth = 1;
    return q;
  }
  if (topic == topics::status) {
    q.reliability = bus::Reliability::reliable;
    q.history_depth = 64;
    return q;
  }
  if (topic == topics::human_force_cmd) {
    // A person's command: none may be lost (a lost release would push on for its hold time).
    q.reliability = bus::Reliability::reliable;
    q.history_depth = 16;
    return q;
  }
  if (topic == topics::position_ctrl_state || topic == topics::admittance_state ||
      topic == topics::bridge_state) {
    // A restarted controller reads the last published state (restart with state).
    q.reliability = bus::Reliability::reliable;
    q.durability = bus::Durability::transient_local;
    q.history_depth = 1;
    return q;
  }
  if (mode == Mode::lockstep) {
    q.reliability = bus::Reliability::reliable;
    q.history_depth = 64;
    return q;
  }
  q.reliability = bus::Reliability::best_effort;
  q.history_depth = 1;
  // No DDS deadline on the 1 kHz streams: Fast DDS 2.9 re-arms a timer per sample and instance,
  // which cost more CPU than the whole chain on this machine. Staleness is the application's
  // freshness check (step index and source timestamp).
  (void)rate_hz;
  return q;
}

}  // namespace

}  // namespace tandem::runtime
