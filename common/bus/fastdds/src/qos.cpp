// The QoS of Tandem's bus in Fast DDS terms, and the clock of a sample's reception.
#include <time.h>

#include "fast_backend.hpp"

namespace tandem::bus::fastdds {

// Fast DDS durations; zero means "not set" in tandem::bus::Qos, i.e. infinite.
Duration_t to_duration(Duration d) {
  if (d <= Duration::zero()) return eprosima::fastrtps::c_TimeInfinite;
  const int64_t ns = d.count();
  return Duration_t(static_cast<int32_t>(ns / 1'000'000'000),
                    static_cast<uint32_t>(ns % 1'000'000'000));
}

Duration_t to_finite_duration(Duration d) {
  const int64_t ns = std::max<int64_t>(0, d.count());
  return Duration_t(static_cast<int32_t>(ns / 1'000'000'000),
                    static_cast<uint32_t>(ns % 1'000'000'000));
}

int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The history depth is the bus's to check (check_endpoint), for both vendors.
void check_qos(const Qos& qos, const std::string& topic) {
  if (qos.deadline < Duration::zero() || qos.liveliness_lease < Duration::zero()) {
    throw BusError("topic '" + topic + "': negative deadline or liveliness lease: expected zero "
                   "(off) or a positive duration");
  }
}

}  // namespace tandem::bus::fastdds
