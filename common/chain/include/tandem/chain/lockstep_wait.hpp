// How long a lockstep consumer waits for a step's input before it decides the step without it.
//
// Every consumer starts its wait when the step's plant state arrives, which reaches them all at
// the same moment. Were the waits equal, a stage whose input went missing would decide the step
// (with its failsafe's output) at the same moment as the stage after it gives up waiting for
// that output, and which of the two came first would be the machine's choice: the run would
// differ from tandem-sim's, where an upstream stage's decision is always there. So each
// consumer waits one input timeout longer than the one before it in the chain
// (docs/failsafe.md, "Lockstep waits"): a consumer gives up only after every stage upstream
// has decided the step.
#pragma once

#include <string_view>

namespace tandem::chain {

/// The consumers that wait with a timeout, in the chain's order; the value is the multiple of
/// control.failsafe.lockstep_input_timeout_ms each one waits. The attitude controller and the
/// allocator wait without one: their inputs come from a stage that always answers (it decides
/// a missing input of its own by its timeout).
enum class LockstepWaiter : int {
  admittance = 1,      // tandem/human_wrench (the force bridge)
  position_ctrl = 2,   // tandem/reference, and tandem/human_wrench while it follows the person
  agent = 3,           // tandem/allocation/uav<i>
  plant = 4,           // tandem/rotor_cmd, and the chain's telemetry
};

constexpr double lockstep_wait_ms(double input_timeout_ms, LockstepWaiter waiter) {
  return input_timeout_ms * static_cast<int>(waiter);
}

/// The first consumer downstream of `topic` that waits with a timeout: a sample of the topic
/// later than its wait is lost for its step (tandem-sim's delay model, chain::simulate).
constexpr LockstepWaiter first_waiter_of(std::string_view topic) {
  if (topic == "tandem/human_wrench") return LockstepWaiter::admittance;
  if (topic == "tandem/reference") return LockstepWaiter::position_ctrl;
  if (topic == "tandem/setpoint" || topic == "tandem/wrench_cmd" || topic.starts_with("tandem/allocation")) {
    return LockstepWaiter::agent;
  }
  return LockstepWaiter::plant;   // tandem/rotor_cmd, tandem/state
}

}  // namespace tandem::chain
