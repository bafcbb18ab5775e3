// The freshness rule lives with the failsafes in the chain (tandem/chain/liveness.hpp); the
// services name it through the runtime.
#pragma once

#include "tandem/chain/liveness.hpp"

namespace tandem::runtime {
using chain::InputLiveness;
using chain::LivenessTransition;
}  // namespace tandem::runtime
