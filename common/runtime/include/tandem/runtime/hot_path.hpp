// A switch back to the previous hot path, so that `tandem bench` can measure an optimisation of
// the per-step path against what it replaced in one run, on one machine state
// (docs/benchmarks.md, "Hot path before / after"). TANDEM_LEGACY_HOT_PATH=1 restores:
//   - StepDeadline waking the service's main thread on every step (a thread hand-off per step),
//   - position-ctrl keeping its restore reader of tandem/position_ctrl_state for the whole run
//     (so every published controller state was also delivered to itself).
// Anything else (unset, 0) is the current path.
#pragma once

#include <cstdlib>
#include <cstring>

namespace tandem::runtime {

inline bool legacy_hot_path() {
  static const bool legacy = [] {
    const char* v = std::getenv("TANDEM_LEGACY_HOT_PATH");
    return v != nullptr && std::strcmp(v, "1") == 0;
  }();
  return legacy;
}

}  // namespace tandem::runtime
