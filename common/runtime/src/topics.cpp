#include "tandem/runtime/topics.hpp"

#include <chrono>
#include <stdexcept>

namespace tandem::runtime {

Mode parse_mode(const std::string& text) {
  if (text == "lockstep") return Mode::lockstep;
  if (text == "realtime") return Mode::realtime;
  throw std::invalid_argument("mode '" + text + "': expected lockstep or realtime");
}

const char* to_string(Mode mode) { return mode == Mode::lockstep ? "lockstep" : "realtime"; }

bus::Qos qos_for(const std::string& topic, Mode mode, double rate_hz) {
  bus::Qos q;
  if (topic == topics::heartbeat) {
    q.reliability = bus::Reliability::reliable;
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
  // Deadline: 10 periods. It is only an extra signal (liveliness/deadline are slower than the
  // application's freshness check; see docs/failsafe.md).
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  q.deadline = std::chrono::duration_cast<bus::Duration>(period * 10);
  return q;
}

}  // namespace tandem::runtime
