#include "tandem/chain/stages.hpp"

#include <limits>

#include <algorithm>
#include <array>
#include <span>
#include <stdexcept>
#include <string>

#include "by_id.hpp"
#include "message_fields.hpp"
#include "tandem/chain/field_map.hpp"

namespace tandem::chain {

using detail::by_id;
using detail::vec;

// ---------------------------------------------------------------- force bridge

namespace {
// tandem/human_wrench: the estimate (control::WrenchEstimate).
const auto& human_wrench_fields() {
  static const auto fields = fields::map<msg::HumanWrench>(
      fields::bind(&msg::HumanWrench::force_n, [](auto& e) -> auto& { return e.force_n; }),
      fields::bind(&msg::HumanWrench::torque_nm, [](auto& e) -> auto& { return e.torque_nm; }),
      fields::bind(&msg::HumanWrench::tared, [](auto& e) -> auto& { return e.tared; }));
  return fields;
}
static_assert(fields::covers_all<msg::HumanWrench, std::remove_cvref_t<decltype(human_wrench_fields())>>(1),   // + the header
              "a field of tandem::HumanWrench is not mapped: add its line above");
}  // namespace

ForceBridgeStage::ForceBridgeStage(const control::Params& params)
    : estimator_(params.controller_model, params.plant.sensors, params.control.bridge, params.control.dt_s()),
      estimator_state_(estimator_.initial_state()),
      sensor_count_(params.controller_model.uav_count()) {}

msg::HumanWrench ForceBridgeStage::step(const std::vector<msg::FtRaw>& readings, const msg::PlantState& state) {
  const auto ordered = by_id(readings, sensor_count_, [](const msg::FtRaw& r) { return int(r.sensor_id); }, "force-torque readings");
  std::array<control::FtReading, control::kMaxUavs> ft;
  for (int i = 0; i < sensor_count_; ++i) detail::ft_reading_fields().from_message(*ordered[i], ft[i]);
  const control::WrenchEstimate est =
      estimator_.update(estimator_state_, std::span<const control::FtReading>(ft.data(), static_cast<std::size_t>(sensor_count_)),
                        vec(state.attitude_rad), vec(state.accel_mps2));
  msg::HumanWrench out;
  out.header.step = state.header.step;
  human_wrench_fields().to_message(est, out);
  return out;
}

msg::BridgeState ForceBridgeStage::tare_message(long long step) const {
  msg::BridgeState m;
  m.header.step = step;
  m.sensor_count = static_cast<std::uint8_t>(sensor_count_);
  for (int i = 0; i < sensor_count_ && estimator_state_.tared; ++i) {
    for (int a = 0; a < 3; ++a) {
      m.force_bias_n[3 * i + a] = estimator_state_.force_bias[i](a);
      m.torque_bias_nm[3 * i + a] = estimator_state_.torque_bias[i](a);
    }
  }
  return m;
}

void ForceBridgeStage::restore(const msg::BridgeState& m) {
  if (m.sensor_count != sensor_count_) {
    throw std::invalid_argument("bridge state for " + std::to_string(m.sensor_count) + " sensors, expected " +
                                std::to_string(sensor_count_));
  }
  estimator_state_.force_bias.assign(sensor_count_, Vec3::Zero());
  estimator_state_.torque_bias.assign(sensor_count_, Vec3::Zero());
  for (int i = 0; i < sensor_count_; ++i) {
    for (int a = 0; a < 3; ++a) {
      estimator_state_.force_bias[i](a) = m.force_bias_n[3 * i + a];
      estimator_state_.torque_bias[i](a) = m.torque_bias_nm[3 * i + a];
    }
  }
  estimator_state_.tared = true;
}

// ---------------------------------------------------------------- admittance

namespace {
// tandem/reference: the generator's output of step k (control::ReferenceOutput) ...
const auto& reference_output_fields() {
  static const auto fields = fields::map<msg::Reference>(
      fields::bind(&msg::Reference::phase, [](auto& r) -> auto& { return r.phase; }),
      fields::bind(&msg::Reference::position_m, [](auto& r) -> auto& { return r.position_m; }),
      fields::bind(&msg::Reference::velocity_mps, [](auto& r) -> auto& { return r.velocity_mps; }),
      fields::bind(&msg::Reference::accel_mps2, [](auto& r) -> auto& { return r.accel_mps2; }),
      fields::bind(&msg::Reference::gated_force_n, [](auto& r) -> auto& { return r.gated_force_n; }));
  return fields;
}
// ... and the generator's whole state after it (control::ReferenceState): published with every
// reference, restored from the last one.
const auto& reference_state_fields() {
  static const auto fields = fields::map<msg::Reference>(
      fields::bind(&msg::Reference::generator_phase, [](auto& s) -> auto& { return s.phase; }),
      fields::bind(&msg::Reference::admittance_position_m, [](auto& s) -> auto& { return s.admittance.position_m; }),
      fields::bind(&msg::Reference::admittance_velocity_mps, [](auto& s) -> auto& { return s.admittance.velocity_mps; }),
      fields::bind(&msg::Reference::hold_point_m, [](auto& s) -> auto& { return s.admittance.hold_point_m; }),
      fields::bind(&msg::Reference::filtered_force_n, [](auto& s) -> auto& { return s.admittance.filtered_force_n; }),
      fields::bind(&msg::Reference::gated_impulse_ns, [](auto& s) -> auto& { return s.admittance.gated_impulse_ns; }),
      fields::bind(&msg::Reference::landing_start_m, [](auto& s) -> auto& { return s.landing_start_m; }),
      fields::bind(&msg::Reference::landing_replanned_step, [](auto& s) -> auto& { return s.landing_replanned_step; }));
  return fields;
}
static_assert(fields::covers_all<msg::Reference, std::remove_cvref_t<decltype(reference_output_fields())>,
                                 std::remove_cvref_t<decltype(reference_state_fields())>>(1),   // + the header
              "a field of tandem::Reference is neither output nor state: add its line above");
}  // namespace

AdmittanceStage::AdmittanceStage(const control::Params& params, const control::Scenario& scenario)
    : generator_(scenario, params.control.admittance, params.control.dt_s()),
      state_(generator_.initial_state()) {}

msg::Reference AdmittanceStage::step(const msg::HumanWrench& wrench) {
  const long long k = wrench.header.step;
  const control::ReferenceOutput r = generator_.step(state_, k, vec(wrench.force_n));
  msg::Reference out;
  out.header.step = k;
  reference_output_fields().to_message(r, out);
  // The generator's whole state after this step's update: a restarted generator resumes from
  // the last reference without a jump (restore()).
  reference_state_fields().to_message(state_, out);
  return out;
}

void AdmittanceStage::reanchor(const msg::PlantState& state) {
  generator_.reanchor(state_, state.header.step, vec(state.position_m), vec(state.velocity_mps));
}

void AdmittanceStage::restore(const msg::Reference& m) { reference_state_fields().from_message(m, state_); }

// ---------------------------------------------------------------- position

void stamp_applied_modes(msg::PlantState& state, const std::vector<msg::RotorCmd>& applied) {
  state.control_mode = 0;
  state.uav_mode.fill(0);
  for (std::size_t i = 0; i < applied.size(); ++i) {
    state.control_mode = std::max(state.control_mode, applied[i].mode);
    if (i < state.uav_mode.size()) state.uav_mode[i] = applied[i].mode;
  }
}

control::AdmittanceParams failsafe_admittance(const control::Params& params) {
  control::AdmittanceParams a = params.control.admittance;
  const double tau = params.control.failsafe.stop_time_constant_s;
  for (int i = 0; i < 3; ++i) a.virtual_damping_nspm[i] = std::max(a.virtual_damping_nspm[i], a.virtual_mass_kg[i] / tau);
  return a;
}

ReferenceCoast::ReferenceCoast(const control::Params& params)
    : admittance_(failsafe_admittance(params), params.control.dt_s()),
      min_blend_steps_(std::max(1, params.control.failsafe.handback_blend_steps)),
      blend_steps_(min_blend_steps_),
      dt_s_(params.control.dt_s()),
      max_blend_speed_mps_(params.control.failsafe.emergency_descent_speed_mps) {}

void ReferenceCoast::start(const msg::Reference& last) {
  last_ = last;
  state_ = control::Admittance::at_rest(vec(last.hold_point_m));
  state_.position_m = vec(last.position_m);
  state_.velocity_mps = vec(last.velocity_mps);
  // The filtered force decays as well: the admittance with zero input.
  state_.filtered_force_n = vec(last.filtered_force_n);
}

msg::Reference ReferenceCoast::next(long long step, const msg::HumanWrench* wrench) {
  msg::Reference r = last_;
  r.header.step = step;
  r.position_m = to_array(state_.position_m);
  r.velocity_mps = to_array(state_.velocity_mps);
  r.accel_mps2 = to_array(admittance_.acceleration(state_));
  // The person's horizontal force (none while the bridge tares or is lost); the height holds.
  Vec3 force = Vec3::Zero();
  if (wrench && wrench->tared) force = Vec3(wrench->force_n[0], wrench->force_n[1], 0.0);
  r.gated_force_n = to_array(admittance_.gate(force));
  admittance_.advance(state_, force);
  r.filtered_force_n = to_array(state_.filtered_force_n);
  return r;
}

msg::Reference ReferenceCoast::blend(const msg::Reference& fresh, long long step) {
  if (!blend_step_) return fresh;
  if (*blend_step_ == 0) {
    // The difference of the two at the hand-back; fading it (not mixing the two trajectories,
    // which drift apart while the person pushes) keeps every derivative small.
    const msg::Reference coasting = next(step, nullptr);
    offset_position_m_ = vec(coasting.position_m) - vec(fresh.position_m);
    offset_velocity_mps_ = vec(coasting.velocity_mps) - vec(fresh.velocity_mps);
    offset_accel_mps2_ = vec(coasting.accel_mps2) - vec(fresh.accel_mps2);
    // The smoothstep's peak rate is 1.875 offset / T: a large offset (the admittance's
    // reference went on while the coast held the height) fades no faster than the failsafe's
    // descent speed, instead of asking the vehicle for metres per second.
    const double needed_s = 1.875 * offset_position_m_.norm() / max_blend_speed_mps_;
    blend_steps_ = std::max(min_blend_steps_, static_cast<int>(std::ceil(needed_s / dt_s_)));
  }
  const double alpha = static_cast<double>(++*blend_step_) / blend_steps_;
  if (*blend_step_ >= blend_steps_) blend_step_.reset();
  // Smoothstep (quintic): no kink where the fade starts or ends.
  const double keep = 1.0 - alpha * alpha * alpha * (10.0 - 15.0 * alpha + 6.0 * alpha * alpha);
  msg::Reference r = fresh;
  r.position_m = to_array(vec(fresh.position_m) + keep * offset_position_m_);
  r.velocity_mps = to_array(vec(fresh.velocity_mps) + keep * offset_velocity_mps_);
  r.accel_mps2 = to_array(vec(fresh.accel_mps2) + keep * offset_accel_mps2_);
  return r;
}

control::CommandLimits command_limits(const control::Params& params) {
  const control::CommandFilterParams& f = params.control.command_filter;
  control::CommandLimits limits;
  if (f.max_rate_radps > 0.0) limits.max_rate_radps = Vec3::Constant(f.max_rate_radps);
  if (f.accel_authority_fraction > 0.0) {
    const control::VehicleParams& model = params.controller_model;
    const control::Allocator allocator(model, params.control.allocation);
    const Vec3 authority = allocator.moment_authority(model.total_mass_kg() * model.gravity_mps2);
    limits.max_accel_radps2 = f.accel_authority_fraction * authority.cwiseQuotient(model.total_inertia_kgm2());
    // An axis without authority at hover (a degenerate geometry) keeps an unlimited command
    // rather than none: the attitude loop's own limits then act alone.
    for (int i = 0; i < 3; ++i) {
      if (!(limits.max_accel_radps2[i] > 0.0)) limits.max_accel_radps2[i] = std::numeric_limits<double>::infinity();
    }
  }
  return limits;
}

control::CommandLimits command_limits_held(const control::Params& params) {
  control::CommandLimits limits = command_limits(params);
  const control::CommandFilterParams& f = params.control.command_filter;
  if (!(f.accel_authority_fraction > 0.0)) return limits;
  const control::VehicleParams& model = params.controller_model;
  const control::Allocator allocator(model, params.control.allocation);
  const int n = model.uav_count();
  const double weight = model.total_mass_kg() * model.gravity_mps2;
  // Any one UAV frozen at its hover share: the smallest authority left over the N cases.
  Vec3 authority = Vec3::Constant(std::numeric_limits<double>::infinity());
  for (int i = 0; i < n && i < control::kMaxUavs; ++i) {
    control::FixedUavs fixed;
    fixed.fixed[static_cast<std::size_t>(i)] = true;
    fixed.u_d[static_cast<std::size_t>(i)] = Vec4(weight / n, 0.0, 0.0, 0.0);
    authority = authority.cwiseMin(allocator.moment_authority_around(weight, fixed));
  }
  // The whole authority left, not accel_authority_fraction of it: allocate_around puts the
  // moments first and moves the thrust for them. With half of it the beam's roll followed so
  // slowly that 3.5 N pushes along y drifted the landing 1.0 m; with all of it 0.74 m.
  const Vec3 accel = authority.cwiseQuotient(model.total_inertia_kgm2());
  for (int i = 0; i < 3; ++i) {
    if (accel[i] > 0.0) limits.max_accel_radps2[i] = std::min(limits.max_accel_radps2[i], accel[i]);
  }
  return limits;
}

bool any_held(const msg::PlantState& state) {
  for (bool held : state.command_held) {
    if (held) return true;
  }
  return false;
}

namespace {

control::ThrustRange thrust_range(const control::Params& params) {
  const control::Allocator allocator(params.controller_model, params.control.allocation);
  return {allocator.min_thrust_n(), allocator.max_thrust_n()};
}
}  // namespace

PositionStage::PositionStage(const control::Params& params)
    : controller_(params.control.position, params.controller_model, params.control.dt_s(), thrust_range(params)),
      filter_(params.control.command_filter, params.control.dt_s(), command_limits(params)),
      held_filter_(params.control.command_filter, params.control.dt_s(), command_limits_held(params)),
      freeze_when_not_in_control_(params.control.position.adaptation_law == control::AdaptationLaw::robust),
      controller_state_(controller_.initial_state()) {}

// tandem/position_ctrl_state: the stage's whole state, published and restored.
const auto& PositionStage::state_fields() {
  static const auto fields = fields::map<msg::PositionCtrlState>(
      fields::bind(&msg::PositionCtrlState::kv_hat, [](auto& p) -> auto& { return p.controller_state_.kv_hat; }),
      fields::bind(&msg::PositionCtrlState::filter_value_rad, [](auto& p) -> auto& { return p.filter_state_.value; }),
      fields::bind(&msg::PositionCtrlState::filter_rate_radps, [](auto& p) -> auto& { return p.filter_state_.rate; }),
      fields::bind(&msg::PositionCtrlState::compensation_position_m,
                   [](auto& p) -> auto& { return p.controller_state_.compensation_position_m; }),
      fields::bind(&msg::PositionCtrlState::compensation_velocity_mps,
                   [](auto& p) -> auto& { return p.controller_state_.compensation_velocity_mps; }));
  static_assert(fields::covers_all<msg::PositionCtrlState, std::remove_cvref_t<decltype(fields)>>(1),   // + the header
                "a field of tandem::PositionCtrlState is not mapped: add its line above");
  return fields;
}

void PositionStage::restore(const msg::PositionCtrlState& published) { state_fields().from_message(published, *this); }

msg::PositionCtrlState PositionStage::published_state(long long step) const {
  msg::PositionCtrlState st;
  st.header.step = step;
  state_fields().to_message(*this, st);
  return st;
}

namespace {
// tandem/setpoint: the command filter's output (control::FilteredCommand), written by the
// position stage and read back by the attitude stage ...
const auto& filtered_command_fields() {
  static const auto fields = fields::map<msg::AttitudeSetpoint>(
      fields::bind(&msg::AttitudeSetpoint::attitude_cmd_rad, [](auto& c) -> auto& { return c.value; }),
      fields::bind(&msg::AttitudeSetpoint::attitude_rate_cmd_radps, [](auto& c) -> auto& { return c.rate; }),
      fields::bind(&msg::AttitudeSetpoint::attitude_accel_cmd_radps2, [](auto& c) -> auto& { return c.accel; }));
  return fields;
}
// ... and the position law's output (control::PositionControlOutput).
const auto& position_output_fields() {
  static const auto fields = fields::map<msg::AttitudeSetpoint>(
      fields::bind(&msg::AttitudeSetpoint::thrust_n, [](auto& pc) -> auto& { return pc.thrust_n; }),
      fields::bind(&msg::AttitudeSetpoint::attitude_des_rad, [](auto& pc) -> auto& { return pc.attitude_des_rad; }),
      fields::bind(&msg::AttitudeSetpoint::position_error_m, [](auto& pc) -> auto& { return pc.position_error_m; }));
  return fields;
}
static_assert(fields::covers_all<msg::AttitudeSetpoint, std::remove_cvref_t<decltype(filtered_command_fields())>,
                                 std::remove_cvref_t<decltype(position_output_fields())>>(2),   // + the header and K_v hat
              "a field of tandem::AttitudeSetpoint is not mapped: add its line above");
// The reference the position law follows (control::PositionReference), read from tandem/reference.
const auto& position_reference_fields() {
  static const auto fields = fields::map<msg::Reference>(
      fields::bind(&msg::Reference::position_m, [](auto& r) -> auto& { return r.position_m; }),
      fields::bind(&msg::Reference::velocity_mps, [](auto& r) -> auto& { return r.velocity_mps; }),
      fields::bind(&msg::Reference::accel_mps2, [](auto& r) -> auto& { return r.accel_mps2; }));
  return fields;
}
}  // namespace

msg::AttitudeSetpoint PositionStage::step(const msg::Reference& reference, const msg::PlantState& state) {
  control::PositionReference ref;
  position_reference_fields().from_message(reference, ref);
  const auto phase = static_cast<control::MissionPhase>(reference.phase);
  msg::AttitudeSetpoint out;
  out.header.step = state.header.step;

  // Around a held UAV (a lost agent) the attitude follows only as fast as the authority left.
  const control::CommandFilter& filter = any_held(state) ? held_filter_ : filter_;
  control::PositionControlOutput pc;
  // Once the mission has landed and the system rests on the ground, the rotors idle: zero
  // thrust and a level attitude (the mixer then gives every rotor its minimum speed).
  const bool idle = phase == control::MissionPhase::landed && state.on_ground;
  if (!idle) {
    pc = controller_.compute(ref, vec(state.position_m), vec(state.velocity_mps), controller_state_);
    // No wind-up while the agents fly on their own (state.control_mode != 0): this step's
    // output does not reach the rotors, so its error is not the law's to integrate.
    const bool in_control = state.control_mode == 0;
    if (in_control || !freeze_when_not_in_control_) {
      controller_.adapt(controller_state_, pc, filter.limiting(filter_state_, pc.attitude_des_rad));
    }
  }
  const control::FilteredCommand cmd = filter.output(filter_state_, pc.attitude_des_rad);
  // Command-filter compensation (robust law): what the clamp and the limited filter did not
  // deliver of U_v this step, in x and y.
  if (!idle && freeze_when_not_in_control_) {
    const bool limited = pc.saturated || filter.limiting(filter_state_, pc.attitude_des_rad);
    control::Vec3 unachieved = control::Vec3::Zero();
    if (limited) {
      unachieved = controller_.virtual_control_of(cmd.value, pc.virtual_control_mps2.z()) - pc.virtual_control_mps2;
      unachieved.z() = 0.0;
    }
    if (limited || !controller_state_.compensation_position_m.isZero() || !controller_state_.compensation_velocity_mps.isZero()) {
      controller_.compensate(controller_state_, unachieved);
    }
  }
  filter.advance(filter_state_, pc.attitude_des_rad);

  position_output_fields().to_message(pc, out);
  filtered_command_fields().to_message(cmd, out);
  out.kv_hat = to_array(controller_state_.kv_hat);
  return out;
}

// ---------------------------------------------------------------- attitude

AttitudeStage::AttitudeStage(const control::Params& params)
    : controller_(params.control.attitude, params.controller_model),
      allocation_(params.controller_model, params.control.allocation) {}

msg::WrenchCmd AttitudeStage::step(const msg::AttitudeSetpoint& setpoint, const msg::PlantState& state) const {
  control::FilteredCommand cmd;
  filtered_command_fields().from_message(setpoint, cmd);
  // Around held UAVs (a lost agent) the allocator's achievable set is the one left.
  const control::FixedUavs held = held_uavs(state, allocation_.uav_count());
  const Vec3 limit = !controller_.params().saturation_aware ? Vec3::Constant(std::numeric_limits<double>::infinity())
                     : held.count(allocation_.uav_count()) > 0 ? allocation_.moment_authority_around(setpoint.thrust_n, held)
                                                               : allocation_.moment_authority(setpoint.thrust_n);
  const control::AttitudeControlOutput a =
      controller_.compute(cmd, vec(state.attitude_rad), vec(state.euler_rate_radps), limit);
  msg::WrenchCmd out;
  out.header.step = setpoint.header.step;
  out.thrust_n = setpoint.thrust_n;
  // With zero thrust (idle on the ground) there is nothing to steer with.
  out.moment_nm = setpoint.thrust_n > 0.0 ? to_array(a.moment_nm) : std::array<double, 3>{0.0, 0.0, 0.0};
  out.sliding_surface = to_array(a.sliding_surface);
  // The allocator allocates around the UAVs this state reports held.
  out.command_held = state.command_held;
  out.held_thrust_n = state.held_thrust_n;
  out.held_moment_nm = state.held_moment_nm;
  return out;
}

// ---------------------------------------------------------------- allocator

AllocatorStage::AllocatorStage(const control::Params& params)
    : allocator_(params.controller_model, params.control.allocation) {}

namespace {
template <class Msg>
control::FixedUavs held_of(const Msg& m, int uav_count) {
  control::FixedUavs fixed;
  for (int i = 0; i < uav_count && i < control::kMaxUavs; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (!m.command_held[u]) continue;
    fixed.fixed[u] = true;
    fixed.u_d[u] = Vec4(m.held_thrust_n[u], m.held_moment_nm[3 * u], m.held_moment_nm[3 * u + 1], m.held_moment_nm[3 * u + 2]);
  }
  return fixed;
}
}  // namespace

control::FixedUavs held_uavs(const msg::PlantState& state, int uav_count) { return held_of(state, uav_count); }
control::FixedUavs held_uavs(const msg::WrenchCmd& wrench, int uav_count) { return held_of(wrench, uav_count); }

const std::vector<msg::Allocation>& AllocatorStage::step(const msg::WrenchCmd& wrench) const {
  const Vec4 w(wrench.thrust_n, wrench.moment_nm[0], wrench.moment_nm[1], wrench.moment_nm[2]);
  const int n = allocator_.uav_count();
  const control::FixedUavs fixed = held_uavs(wrench, n);
  control::AllocationResult r = allocator_.allocate_around(w, fixed);
  if (fixed.count(n) > 0 && !(wrench.thrust_n > 0.0)) {
    // Idle (landed, on the ground): the free UAVs idle their rotors; on the ground the held
    // UAVs' offset moment tilts nothing (the plant rests while the thrust is below the weight).
    for (int i = 0; i < n; ++i) {
      if (!fixed.fixed[static_cast<std::size_t>(i)]) r.u_d.segment<4>(4 * i).setZero();
    }
  }
  // Each UAV's share of what could not be allocated: its slice of the unsaturated solution
  // minus what it was given.
  const control::PerUavVector missing = r.u_d_unsaturated - r.u_d;
  std::vector<msg::Allocation>& out = out_;
  out.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    msg::Allocation& a = out[i];
    a.uav_id = static_cast<std::uint8_t>(i + 1);
    a.header.step = wrench.header.step;
    a.uav_count = static_cast<std::uint8_t>(n);
    a.thrust_n = r.u_d(4 * i);
    a.moment_nm = {r.u_d(4 * i + 1), r.u_d(4 * i + 2), r.u_d(4 * i + 3)};
    a.unallocated_thrust_n = missing(4 * i);
    a.unallocated_moment_nm = {missing(4 * i + 1), missing(4 * i + 2), missing(4 * i + 3)};
    for (int j = 0; j < 4; ++j) a.rotor_saturated[j] = r.rotor_saturated[i][j];
  }
  return out;
}

// ---------------------------------------------------------------- agent

AgentStage::AgentStage(const control::Params& params, int uav_id)
    : uav_id_(uav_id), mixer_(params.controller_model.arm_length_m, params.controller_model.rotor) {
  if (uav_id < 1 || uav_id > params.controller_model.uav_count()) {
    throw std::invalid_argument("uav id " + std::to_string(uav_id) + " is out of range: expected 1.." +
                                std::to_string(params.controller_model.uav_count()));
  }
}

msg::RotorCmd AgentStage::step(const msg::Allocation& allocation) const {
  const control::RotorSpeeds s = mixer_.rotor_speeds(allocation.thrust_n, vec(allocation.moment_nm));
  msg::RotorCmd out;
  out.uav_id = static_cast<std::uint8_t>(uav_id_);
  out.header.step = allocation.header.step;
  for (int j = 0; j < 4; ++j) out.rotor_speed_radps[j] = s.speed_radps(j);
  out.mode = static_cast<std::uint8_t>(RotorMode::normal);
  return out;
}

}  // namespace tandem::chain
