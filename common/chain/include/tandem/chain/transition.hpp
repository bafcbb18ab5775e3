// A failsafe transition as a consumer reports it, and the log its caller drains.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "tandem/msg/enums.hpp"

namespace tandem::chain {

/// The failsafe states a consumer reports: the IDL's tandem::FailsafeMode.
using FailsafeMode = msg::FailsafeMode;

/// One failsafe transition, as the consumer that made it reports it (msg::FailsafeStatus,
/// which carries the modes as their text).
struct Transition {
  long long step = 0;
  std::string input;   // the topic whose loss or return caused it
  FailsafeMode from = FailsafeMode::normal, to = FailsafeMode::normal;
  std::string reason;
};

/// Collects a consumer's transitions until its caller reports them.
class TransitionLog {
 public:
  void add(Transition t) { pending_.push_back(std::move(t)); }
  /// The transitions since the last call, oldest first.
  std::vector<Transition> take() {
    std::vector<Transition> out;
    out.swap(pending_);
    return out;
  }

 private:
  std::vector<Transition> pending_;
};

}  // namespace tandem::chain
