// The failsafes of the chain (docs/failsafe.md) as pure, step-driven state machines: what a
// consumer does at step k when its input of that step is there, late or lost. The distributed
// services and the in-process simulator (chain::simulate with faults) run exactly these, so a
// deterministic fault gives the same flight in both. No DDS, no clocks: the caller says which
// step it is and which samples it has; wall-clock timing (realtime state loss) stays with the
// service, which calls in here with the elapsed time.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "tandem/chain/emergency.hpp"
#include "tandem/chain/liveness.hpp"
#include "tandem/chain/stages.hpp"
#include "tandem/chain/transition.hpp"
#include "tandem/control/watchdog.hpp"

namespace tandem::chain {

/// The plant's hold-command transition of UAV `uav_id`: its rotor commands lost (t.now_live
/// false) or back.
Transition hold_command_transition(long long step, int uav_id, const LivenessTransition& t);

/// Freshness of one input as the failsafe rules count it: lost after `stale_after_periods`
/// (realtime: at least `realtime_min_stale_ms`), handed back after `handback_fresh_inputs`
/// fresh steps. Tolerance 1: during a failsafe a step is decided without waiting, so the
/// returning input of that step arrives just after it. An input lost again within
/// `flap_latch_s` of its hand-back stays lost (Flapping::latch), except where staying in the
/// failsafe is worse than flapping (Flapping::hand_back: the plant's hold-command).
enum class Flapping { latch, hand_back };
InputLiveness failsafe_liveness(const control::Params& params, bool realtime, Flapping flapping = Flapping::latch);

/// The person's wrench as a failsafe that follows the person takes it (the agents' local
/// controller, the position controller's coast): the wrench offered for a step while the
/// bridge's wrench is live, none once it is lost (then the failsafe comes to rest). Offered:
/// lockstep, the step's own (the consumer waits for it while live); realtime, the newest.
class FollowedWrench {
 public:
  FollowedWrench(const control::Params& params, bool realtime) : live_(failsafe_liveness(params, realtime)) {}
  void saw(long long step) { live_.saw(step); }
  bool live() const { return live_.live(); }
  bool established() const { return live_.established(); }
  /// Evaluates step k (once per step, in order) and returns the wrench to follow.
  const msg::HumanWrench* at(long long k, const msg::HumanWrench* offered) {
    live_.evaluate(k);
    return live_.live() ? offered : nullptr;
  }

 private:
  InputLiveness live_;
};

/// An agent's failsafe states: normal, emergency, ready, handback, state_lost of the IDL's
/// FailsafeMode.
using AgentMode = FailsafeMode;

/// An actuator agent's failsafe (docs/failsafe.md): its slice of the allocation through the
/// mixer; a stale allocation (position controller, attitude controller or allocator lost) or a
/// tripped loss-of-control watchdog engages the local emergency controller; so does another
/// UAV on its local controller (state.uav_mode: the agents fly one vehicle, all on the chain or
/// all on their local controllers). After enough fresh allocations an agent is ready, and the
/// ready agents hand back, with a blend, once no UAV's local controller is engaged for its own
/// sake (never after a loss of control); a lost plant state (realtime) holds the last command,
/// then ramps the thrust down.
class AgentFailsafe {
 public:
  AgentFailsafe(const control::Params& params, int uav_id, bool realtime);

  int uav_id() const { return stage_.uav_id(); }
  AgentMode mode() const { return mode_; }
  /// An allocation sample arrived (its step counts for freshness).
  void saw_allocation(long long step) { allocation_live_.saw(step); }
  bool allocation_live() const { return allocation_live_.live(); }
  bool allocation_established() const { return allocation_live_.established(); }
  /// A wrench of the person arrived (the local controller follows it).
  void saw_wrench(long long step) { wrench_.saw(step); }
  bool wrench_live() const { return wrench_.live(); }
  bool wrench_established() const { return wrench_.established(); }

  /// Step k's plant state: runs the watchdog and the allocation's freshness. In emergency the
  /// local controller's command for this state is returned (it follows `wrench`, the person's
  /// of step k; nullptr: none); otherwise nothing, and the caller applies command() (the
  /// allocation is there) or hold() (not yet).
  std::optional<msg::RotorCmd> decide(const msg::PlantState& state, const msg::HumanWrench* wrench);
  /// The chain's allocation for the latest state's step: normal, or blended in the hand-back.
  msg::RotorCmd command(const msg::Allocation& allocation, long long step);
  /// The allocation of step k is missing but not yet lost: the last command, held.
  msg::RotorCmd hold(long long step);

  /// Realtime: no plant state for a while (the service times it). Holds the last command,
  /// then ramps its thrust down (control::state_loss_speed_scale).
  void state_lost(long long step, const std::string& reason);
  msg::RotorCmd state_loss_command(double since_loss_s);
  /// True once the ramp has stopped the rotors (the service logs it once).
  bool rotors_stopped() const { return rotors_stopped_; }
  void state_returned(long long step);

  const std::optional<msg::RotorCmd>& last_command() const { return last_cmd_; }
  /// The local controller's slice of the last decided step, while it is engaged.
  const std::optional<msg::Allocation>& local_slice() const { return local_slice_; }
  TransitionLog& transitions() { return transitions_; }

 private:
  void transition(long long step, AgentMode to, const std::string& input, const std::string& reason);
  msg::RotorCmd publishable(msg::RotorCmd c, long long step, RotorMode m);

  control::FailsafeParams fs_;
  AgentStage stage_;
  EmergencyController local_;
  int uav_count_;
  control::LossOfControlWatchdog watchdog_;
  InputLiveness allocation_live_;
  std::optional<msg::PlantState> state_;
  FollowedWrench wrench_;
  std::optional<msg::Allocation> local_slice_;   // the local controller's, of state_'s step
  bool provisional_anchor_ = false;               // engaged on a state with control_mode 0
  std::optional<msg::RotorCmd> last_cmd_;
  msg::RotorCmd state_lost_cmd_{};
  AgentMode mode_ = AgentMode::normal, before_state_loss_ = AgentMode::normal;
  int blend_step_ = 0;
  bool lost_control_ = false, rotors_stopped_ = false;
  TransitionLog transitions_;
};

/// The position controller's reference failsafe: while the admittance's reference is lost it
/// goes on from the last one with the admittance's model and the person's horizontal force
/// (ReferenceCoast: it follows the person, and comes to rest when nobody pushes) and holds the
/// height; after `emergency_hold_s` it descends at `emergency_descent_speed_mps` and lands, as
/// the agents' local controller does (the admittance generates the mission's landing: without
/// it nobody else would). The returning reference is blended back in.
class ReferenceFailsafe {
 public:
  ReferenceFailsafe(const control::Params& params, bool realtime);
  void saw_reference(long long step) { live_.saw(step); }
  bool live() const { return live_.live(); }
  bool established() const { return live_.established(); }
  /// A wrench of the person arrived (the coast follows it).
  void saw_wrench(long long step) { wrench_.saw(step); }
  bool wrench_live() const { return wrench_.live(); }
  bool wrench_established() const { return wrench_.established(); }
  /// The reference to fly at step k: `this_step` is the admittance's reference of step k
  /// (lockstep; nullptr when it is not in), `newest` the newest one received (nullptr before
  /// the first), `wrench` the person's of step k (nullptr: none). Nothing before the first
  /// reference.
  std::optional<msg::Reference> select(long long step, const msg::Reference* this_step, const msg::Reference* newest,
                                       const msg::HumanWrench* wrench);
  bool coasting() const { return coasting_; }
  TransitionLog& transitions() { return transitions_; }

 private:
  InputLiveness live_;
  FollowedWrench wrench_;
  ReferenceCoast coast_;
  double dt_, hold_s_;
  GuidedDescent descent_;
  long long coast_start_ = 0;
  bool coasting_ = false, landed_ = false;
  FailsafeMode mode_ = FailsafeMode::normal;    // normal, follow_person or handback
  std::string returned_reason_;    // why the reference counts as back, this step
  TransitionLog transitions_;
};

/// The admittance's force failsafe: the bridge's wrench lost -> the admittance reads the
/// force-torque sensors itself (it runs the bridge's estimator on tandem/ft_raw beside the
/// bridge, with the bridge's tare, and so follows the person on the same wrench), or zero
/// force if it has no tared estimate (the reference comes to rest and holds); while the chain
/// does not fly the vehicle (state.control_mode != 0) or after a restart the generator
/// re-anchors to the measured motion (bumpless hand-back).
class AdmittanceFailsafe {
 public:
  AdmittanceFailsafe(const control::Params& params, const control::Scenario& scenario, bool realtime);
  /// Step k's raw sensor readings (every step, before produce()): the admittance's own
  /// estimate of the person's wrench, used while the bridge's is lost.
  void observe(const std::vector<msg::FtRaw>& readings, const msg::PlantState& state);
  /// The bridge's tare (tandem/bridge_state): a restarted admittance estimates with it instead
  /// of taring in flight.
  void restore_tare(const msg::BridgeState& tare) { sensors_.restore(tare); }
  bool sensors_tared() const { return sensors_.tared(); }
  void saw_wrench(long long step) { live_.saw(step); }
  bool live() const { return live_.live(); }
  bool established() const { return live_.established(); }
  /// Evaluates the wrench's freshness at step k (once per step, before produce()).
  void evaluate(long long step);
  /// The reference of `state`'s step from `wrench` (nullptr: none for this step -> zero force;
  /// while the bridge's wrench is lost, the admittance's own estimate).
  /// Realtime: steps the generator over a gap since the last produced step with the same force
  /// (a lost sample would lose its period of the push's integral), at most 100 steps.
  msg::Reference produce(const msg::HumanWrench* wrench, const msg::PlantState& state, bool realtime_catch_up);
  /// Restart with state: resume where the predecessor's last reference left the generator, at
  /// rest, re-anchoring at once.
  void resume(msg::Reference last);
  AdmittanceStage& stage() { return stage_; }
  long long done_step() const { return done_step_; }
  TransitionLog& transitions() { return transitions_; }

 private:
  AdmittanceStage stage_;
  ForceBridgeStage sensors_;
  std::optional<msg::HumanWrench> sensed_;   // its own estimate, of the newest observed step
  InputLiveness live_;
  FailsafeMode lost_as_ = FailsafeMode::zero_force;   // the failsafe the loss engaged
  long long stale_after_;                     // periods: a gap this long in its own clock re-anchors
  long long done_step_ = -1;
  bool resumed_ = false;
  TransitionLog transitions_;
};

/// The plant's hold-command: a UAV whose rotor command is missing keeps its last one (the ESC
/// keeps its setpoint); the applied mode is the highest of the commands (the state's
/// control_mode of the next step). Handed back after handback_fresh_inputs fresh commands,
/// every time: unlike the agents' failsafes it never latches.
class CommandHold {
 public:
  CommandHold(const control::Params& params, int uav_count, bool realtime);
  /// The commands to apply at step k: `this_step[i]` is UAV i+1's command of this step,
  /// `newest[i]` its newest one received (late or not; nullptr: none at all).
  std::vector<msg::RotorCmd> apply(long long step, const std::vector<const msg::RotorCmd*>& this_step,
                                   const std::vector<const msg::RotorCmd*>& newest);
  bool live(int uav_index) const { return live_[static_cast<std::size_t>(uav_index)].live(); }
  bool established(int uav_index) const { return live_[static_cast<std::size_t>(uav_index)].established(); }
  std::uint8_t applied_mode() const { return applied_mode_; }
  long long missing_commands() const { return missing_; }
  TransitionLog& transitions() { return transitions_; }

 private:
  std::vector<InputLiveness> live_;
  std::vector<std::optional<msg::RotorCmd>> last_;
  std::uint8_t applied_mode_ = 0;
  long long missing_ = 0;
  TransitionLog transitions_;
};

}  // namespace tandem::chain
