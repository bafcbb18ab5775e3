// The control chain as message-in, message-out stages.
//
// Each stage wraps the pure control library (common/control) and maps the project's message
// structs (tandem::msg, generated from the IDL) to and from it. The in-process simulator
// (tandem-sim) calls these stages in chain order; each distributed service calls exactly one
// of them on the samples it receives. Both therefore make the same library calls on the same
// data in the same order, which is what makes a lockstep distributed run reproduce tandem-sim
// bit for bit. No DDS, no clocks, no logging here: headers' seq and stamp are the publisher's
// business; a stage sets only header.step.
#pragma once

#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "tandem/control/allocation.hpp"
#include "tandem/control/attitude_controller.hpp"
#include "tandem/control/command_filter.hpp"
#include "tandem/control/force_sensing.hpp"
#include "tandem/control/mixer.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/plant_dynamics.hpp"
#include "tandem/control/position_controller.hpp"
#include "tandem/control/reference_generator.hpp"
#include "tandem/control/scenario.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/world/world.hpp"

namespace tandem::chain {

using control::Vec3;
using control::Vec4;

/// Helpers shared by stages and services.
inline Vec3 to_vec3(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }
inline std::array<double, 3> to_array(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

/// Rotor command modes (RotorCmd.mode): the IDL's tandem::RotorMode.
// handback: blending from the local controller to the chain's allocation (the admittance
// follows the vehicle until the chain flies alone again); ready: the local controller flies,
// this agent's allocation is back and it waits for the other agents to hand back together.
using RotorMode = msg::RotorMode;

/// The state reports a UAV flying a held command (its agent is lost).
bool any_held(const msg::PlantState& state);

/// Who flew the step (for the next PlantState): control_mode, the highest mode applied, and
/// uav_mode, each UAV's.
void stamp_applied_modes(msg::PlantState& state, const std::vector<msg::RotorCmd>& applied);

/// The plant: integrates the dynamics from all agents' rotor commands, applies the scenario's
/// human force, and produces the state and every force-torque sensor's raw reading.
class PlantStage {
 public:
  PlantStage(const control::Params& params, const control::Scenario& scenario);

  long long step() const { return step_; }
  double time_s() const { return step_ * dt_; }
  /// The state of the current step (with the measured accelerations).
  msg::PlantState state_message() const;
  /// Every sensor's raw reading for the current step, given this step's state_message() (draws
  /// the sensor noise: call once per step). The stage's own buffer, valid until the next call
  /// (no allocation per step).
  const std::vector<msg::FtRaw>& sensor_messages(const msg::PlantState& state);
  /// The human force applied during the current step (world frame): the scenario's pulses plus
  /// the live push set for this step.
  const Vec3& human_force() const { return human_force_; }
  /// A person's live push during the current step (control::LivePush), on top of the scenario's
  /// pulses. Call before this step's state_message() and sensor_messages(); it lasts one step.
  void set_live_force(const Vec3& force_n) { human_force_ = scenario_.human_force_at_step(step_, dt_) + force_n; }
  /// Apply one rotor command per UAV (any order; ids 1..N each exactly once) for the current
  /// step and advance to the next step. Speeds are clamped to the plant's rotor limits.
  void apply(const std::vector<msg::RotorCmd>& commands);
  const control::RigidBodyState& rigid_state() const { return world_->state(); }
  /// Reports in `state` (PlantState.command_held, held_thrust_n, held_moment_nm) that UAV
  /// `uav_index` (0-based) flies a held command, with the wrench its rotor speeds applied in
  /// the last step produce (the world's rotor model, after its speed clamp). The plant service
  /// and chain::simulate call this for every UAV whose command is lost (hold-command).
  void mark_held(msg::PlantState& state, int uav_index) const;

 private:
  control::Params params_;
  control::Scenario scenario_;
  double dt_;
  control::Mixer mixer_;                   // the rotor model, for what a held command applies
  control::ForceSensorModel sensors_;
  std::unique_ptr<world::World> world_;    // plant.engine (docs/worlds.md)
  long long step_ = 0;
  std::vector<Vec4> applied_uav_wrench_;   // per UAV [F_qi, tau_qi] of the previous step
  Vec3 human_force_ = Vec3::Zero();      // of the current step
  std::mt19937_64 noise_rng_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
  std::vector<msg::FtRaw> sensor_out_;              // sensor_messages()'s buffer
  std::vector<control::FtReading> readings_;        // and its readings
  std::vector<Vec3> force_body_, torque_body_;      // the world's sensor wrenches
};

/// Force bridge: tares the sensors, compensates the payload's gravity and inertia from the
/// state, combines the sensors and publishes the world-frame human wrench.
class ForceBridgeStage {
 public:
  explicit ForceBridgeStage(const control::Params& params);
  /// `readings` holds one sample per sensor (any order, ids 1..N).
  msg::HumanWrench step(const std::vector<msg::FtRaw>& readings, const msg::PlantState& state);
  bool tared() const { return estimator_state_.tared; }
  /// The tare (for tandem/bridge_state) once tared, and back: a restarted bridge resumes with
  /// its predecessor's biases instead of taring in flight (which would take a push for a bias).
  msg::BridgeState tare_message(long long step) const;
  void restore(const msg::BridgeState& tare);

 private:
  control::WrenchEstimator estimator_;
  control::WrenchEstimatorState estimator_state_;
  int sensor_count_;
};

/// Admittance generator with the mission profile (take-off, interaction, landing).
class AdmittanceStage {
 public:
  AdmittanceStage(const control::Params& params, const control::Scenario& scenario);
  msg::Reference step(const msg::HumanWrench& wrench);
  const control::ReferenceState& state() const { return state_; }
  void restore(const control::ReferenceState& state) { state_ = state; }
  /// Follow the measured motion while the chain is not in control (ReferenceGenerator::reanchor).
  void reanchor(const msg::PlantState& state);
  /// Resume from a reference this stage (or its predecessor) produced: it carries the
  /// generator's whole state after its step (tandem/admittance_state keeps the last one).
  void restore(const msg::Reference& last);

 private:
  control::ReferenceGenerator generator_;
  control::ReferenceState state_;
};

/// The failsafes' admittance (the position controller's coast, the agents' local controller):
/// the admittance's, with its damping raised so that it stops at most with the failsafe's stop
/// time constant (M / C').
control::AdmittanceParams failsafe_admittance(const control::Params& params);

/// The position controller's reference while the admittance is lost: from the last reference
/// the admittance goes on with the person's horizontal force (it follows the person; with no
/// force it comes to rest with its own time constant M/C instead of stopping dead: a velocity
/// step asks for a tilt step the rotors cannot deliver); the height holds.
/// When the admittance returns, its reference is blended in over `handback_blend_steps` (or
/// longer, so that the offset fades at most at `emergency_descent_speed_mps`): the
/// returning admittance starts where the vehicle is, at rest and without the coasting force,
/// so taking it at once would step the acceleration (the tilt) by what the coast still had.
class ReferenceCoast {
 public:
  explicit ReferenceCoast(const control::Params& params);
  void start(const msg::Reference& last);
  /// The reference of `step`; `wrench`: the person's of this step (nullptr: none, no push).
  msg::Reference next(long long step, const msg::HumanWrench* wrench);
  /// The admittance's reference is back: blend from the coast into it from the next blend() on.
  void hand_back() { blend_step_ = 0; }
  bool handing_back() const { return blend_step_.has_value(); }
  /// The reference to fly at `step` during the hand-back: `fresh` plus the coast's difference
  /// from it at the hand-back, faded out smoothly; `fresh` itself once the blend is complete.
  msg::Reference blend(const msg::Reference& fresh, long long step);

 private:
  control::Admittance admittance_;
  int min_blend_steps_, blend_steps_;   // the hand-back's: at least handback_blend_steps
  double dt_s_, max_blend_speed_mps_;
  control::AdmittanceState state_;
  msg::Reference last_;
  std::optional<int> blend_step_;
  Vec3 offset_position_m_ = Vec3::Zero(), offset_velocity_mps_ = Vec3::Zero(), offset_accel_mps2_ = Vec3::Zero();
};

/// What the vehicle can follow: the command filter's rate and acceleration limits from the
/// controllers' model (control.command_filter, docs/control.md "Saturation").
control::CommandLimits command_limits(const control::Params& params);
/// The same with the acceleration limits of the whole authority left around one UAV frozen at
/// its hover share (Allocator::moment_authority_around, the smallest over the UAVs) where that
/// is lower: what the position stage's command filter uses while the state reports a held UAV.
control::CommandLimits command_limits_held(const control::Params& params);

/// Adaptive backstepping position controller plus the attitude command filter.
class PositionStage {
 public:
  explicit PositionStage(const control::Params& params);
  msg::AttitudeSetpoint step(const msg::Reference& reference, const msg::PlantState& state);
  const control::PositionControllerState& controller_state() const { return controller_state_; }
  const control::CommandFilterState& filter_state() const { return filter_state_; }
  void restore(const control::PositionControllerState& controller, const control::CommandFilterState& filter) {
    controller_state_ = controller;
    filter_state_ = filter;
  }
  /// control::PositionController::accel_for_attitude: the reference acceleration that asks for
  /// the state's own roll and pitch.
  control::Vec3 accel_for_attitude(const msg::PlantState& state) const {
    return controller_.accel_for_attitude(to_vec3(state.attitude_rad), to_vec3(state.velocity_mps), state.accel_mps2[2]);
  }
  /// The whole state a standby follows (K_v hat, the command filter and its compensation) from
  /// its message: after it, this stage continues exactly as the stage that published it.
  void restore(const msg::PositionCtrlState& published);
  /// This stage's whole state after `step`, as restore() takes it.
  msg::PositionCtrlState published_state(long long step) const;

 private:
  static const auto& state_fields();   // restore() and published_state(): one list
  control::PositionController controller_;
  control::CommandFilter filter_;
  control::CommandFilter held_filter_;   // while a UAV flies a held command
  bool freeze_when_not_in_control_;
  control::PositionControllerState controller_state_;
  control::CommandFilterState filter_state_;
};

/// FNTSMC attitude controller.
class AttitudeStage {
 public:
  explicit AttitudeStage(const control::Params& params);
  msg::WrenchCmd step(const msg::AttitudeSetpoint& setpoint, const msg::PlantState& state) const;

 private:
  control::AttitudeController controller_;
  control::Allocator allocation_;   // its achievable set bounds the moments asked for
};

/// The held UAVs a state reports, as the allocator takes them (control::FixedUavs).
control::FixedUavs held_uavs(const msg::PlantState& state, int uav_count);
control::FixedUavs held_uavs(const msg::WrenchCmd& wrench, int uav_count);

/// Weighted pseudo-inverse allocation: one Allocation sample per UAV. When the wrench command
/// says that some UAVs fly a held command (their agent is lost: WrenchCmd.command_held, from
/// the plant state), the others are allocated around them (Allocator::allocate_around); a held
/// UAV's sample carries its held wrench.
class AllocatorStage {
 public:
  explicit AllocatorStage(const control::Params& params);
  /// One sample per UAV: the stage's own buffer, valid until the next call (no allocation per step).
  const std::vector<msg::Allocation>& step(const msg::WrenchCmd& wrench) const;
  int uav_count() const { return allocator_.uav_count(); }

 private:
  control::Allocator allocator_;
  mutable std::vector<msg::Allocation> out_;   // step()'s buffer
};

/// One quadrotor's actuator agent: its slice of u_d* through its mixer to rotor speeds.
class AgentStage {
 public:
  AgentStage(const control::Params& params, int uav_id);
  msg::RotorCmd step(const msg::Allocation& allocation) const;
  int uav_id() const { return uav_id_; }

 private:
  int uav_id_;
  control::Mixer mixer_;
};

}  // namespace tandem::chain
