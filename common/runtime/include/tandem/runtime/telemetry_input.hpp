// An input the plant records but does not fly by (tandem/reference, tandem/setpoint,
// tandem/wrench_cmd): the flight record shows the chain's signals of each step. In lockstep the
// barrier waits for the step's sample while the input is live and repeats the newest known once
// it is lost (the failsafes' freshness rule, docs/failsafe.md); in realtime the newest is
// recorded as it is. Not thread-safe: the plant calls it under its own lock.
#pragma once

#include <algorithm>
#include <optional>

#include "tandem/runtime/liveness.hpp"
#include "tandem/runtime/step_inbox.hpp"

namespace tandem::runtime {

template <class T>
class TelemetryInput {
 public:
  explicit TelemetryInput(InputLiveness freshness) : live_(std::move(freshness)) {}

  /// Keeps the sample as the newest if it is; in lockstep also as its step's. False if
  /// lockstep refused it (its step was taken already, or it repeats one).
  bool put(const T& sample, bool lockstep) {
    const bool kept = !lockstep || inbox_.put(sample);
    if (!newest_ || sample.header.step > newest_->header.step) newest_ = sample;
    return kept;
  }

  /// Lockstep: step k need not wait for this input (its sample is in, or the input is lost).
  bool ready(long long k) const { return inbox_.complete(k) || !live_.live(); }
  /// The input was fresh once (before that, the barrier waits as long as for a peer).
  bool established() const { return live_.established(); }
  bool live() const { return live_.live(); }

  /// Lockstep: the value of step k (its sample, else the newest known, possibly late; else the
  /// value of the step before), and the freshness rule told what arrived.
  const T& take(long long k) {
    if (inbox_.complete(k)) {
      value_ = inbox_.take(k).front();
    } else {
      inbox_.drop_before(k + 1);
      if (newest_) value_ = *newest_;
    }
    if (newest_) live_.saw(std::min<long long>(k, newest_->header.step));
    live_.evaluate(k);
    return value_;
  }

  /// Realtime: the newest sample (a default one before the first).
  T newest() const { return newest_ ? *newest_ : T{}; }

 private:
  StepInbox<T> inbox_;
  std::optional<T> newest_;
  InputLiveness live_;
  T value_{};
};

}  // namespace tandem::runtime
