// The restart state store (docs/failsafe.md, "Restart with state"), kept by the plant.
//
// Restart with state needs the last state sample after its writer died: TRANSIENT_LOCAL data
// lives only as long as its writer. The plant (the world: it outlives every other service)
// keeps the newest sample of each state topic and, once the topic has been quiet for
// kQuietSteps steps (its writer stopped, or publishes only once, like the bridge's tare),
// republishes that sample, so a restarted service finds exactly its predecessor's last state.
// In a normal flight that costs no write per step. A hardware plant keeps the same store.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "tandem/runtime/context.hpp"

namespace tandem::runtime {

template <class T>
class KeptState {
 public:
  static constexpr long long kQuietSteps = 3;
  /// Republishes on `topic` (TRANSIENT_LOCAL) the newest sample saw() was given.
  KeptState(ServiceContext& ctx, const std::string& topic) : out_(ctx.publisher<T>(topic, 0)) {}
  /// From the topic's reader. Its own lock, not the plant's: Cyclone delivers the plant's own
  /// republished sample to this reader synchronously, inside republish_if_quiet()'s write.
  void saw(const T& sample) {
    std::lock_guard lock(mutex_);
    if (!latest_ || sample.header.step > latest_->header.step) latest_ = sample;
  }
  /// From the plant's loop only, at step k; publishes outside every lock.
  void republish_if_quiet(long long k) {
    std::optional<T> copy;
    {
      std::lock_guard lock(mutex_);
      if (!latest_ || latest_->header.step <= republished_ || latest_->header.step > k - kQuietSteps) return;
      copy = latest_;
      republished_ = copy->header.step;
    }
    out_.publish(*copy);
  }

 private:
  Publisher<T> out_;
  std::mutex mutex_;
  std::optional<T> latest_;
  long long republished_ = -1;
};

/// The three states of the chain: the position controller's (K_v hat and the filter), the
/// admittance's and the bridge's tare. Subscribes to the first and the last on construction.
/// The admittance's state is its last reference (tandem/reference carries the generator's
/// state), which the plant reads anyway: it hands each one to saw_reference(), and the store
/// republishes the last on tandem/admittance_state, so the admittance writes one sample per step.
class RestartStateStore {
 public:
  explicit RestartStateStore(ServiceContext& ctx);
  /// Every reference the plant receives (from its reader, outside the plant's lock).
  void saw_reference(const msg::Reference& reference) { admittance_->saw(reference); }
  /// At step k, from the plant's loop: republishes what went quiet.
  void keep(long long k);

 private:
  ServiceContext& ctx_;
  // Shared with the readers' callbacks, which may outlive the store by a sample.
  std::shared_ptr<KeptState<msg::PositionCtrlState>> position_;
  std::shared_ptr<KeptState<msg::Reference>> admittance_;
  std::shared_ptr<KeptState<msg::BridgeState>> bridge_;
};

}  // namespace tandem::runtime
