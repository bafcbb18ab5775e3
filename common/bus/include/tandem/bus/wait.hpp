// Waiting for discovery, shared by the backends: neither vendor offers a blocking wait for a
// matched count, so both poll their matched status.
#pragma once

#include <chrono>
#include <thread>

#include "tandem/bus/backend.hpp"

namespace tandem::bus {

/// Polls `matched()` every millisecond until it reaches `count` (true) or `timeout` passes.
template <class Matched>
bool wait_for_matched(Matched matched, int count, Duration timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (matched() >= count) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace tandem::bus
