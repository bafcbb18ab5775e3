#include "tandem/chain/stages.hpp"

#include <limits>

#include <algorithm>
#include <array>
#include <span>
#include <stdexcept>
#include <string>

#include "by_id.hpp"

namespace tandem::chain {

using detail::by_id;
using detail::vec;

// ---------------------------------------------------------------- force bridge

ForceBridgeStage::ForceBridgeStage(const control::Params& params)
    : estimator_(params.controller_model, params.plant.sensors, params.control.bridge, params.control.dt_s()),
      estimator_state_(estimator_.initial_state()),
      sensor_count_(params.controller_model.uav_count()) {}

msg::HumanWrench ForceBridgeStage::step(const std::vector<msg::FtRaw>& readings, const msg::PlantState& state) {
  const auto ordered = by_id(readings, sensor_count_, [](const msg::FtRaw& r) { return int(r.sensor_id); }, "force-torque readings");
  std::array<control::FtReading, control::kMaxUavs> ft;
  for (int i = 0; i < sensor_count_; ++i) {
    ft[i].force_n = vec(ordered[i]->force_n);
    ft[i].torque_nm = vec(ordered[i]->torque_nm);
  }
  const control::WrenchEstimate est =
      estimator_.update(estimator_state_, std::span<const control::FtReading>(ft.data(), static_cast<std::size_t>(sensor_count_)),
                        vec(state.attitude_rad), vec(state.accel_mps2));
  msg::HumanWrench out;
  out.header.step = state.header.step;
  out.force_n = to_array(est.force_n);
  out.torque_nm = to_array(est.torque_nm);
  out.tared = est.tared;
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

AdmittanceStage::AdmittanceStage(const control::Params& params, const control::Scenario& scenario)
    : generator_(scenario, params.control.admittance, params.control.dt_s()),
      state_(generator_.initial_state()) {}

msg::Reference AdmittanceStage::step(const msg::HumanWrench& wrench) {
  const long long k = wrench.header.step;
  const control::ReferenceOutput r = generator_.step(state_, k, vec(wrench.force_n));
  msg::Reference out;
  out.header.step = k;
  out.phase = static_cast<std::uint8_t>(r.phase);
  out.position_m = to_array(r.position_m);
  out.velocity_mps = to_array(r.velocity_mps);
  out.accel_mps2 = to_array(r.accel_mps2);
  out.gated_force_n = to_array(r.gated_force_n);
  // The generator's whole state after this step's update: a restarted generator resumes from
  // the last reference without a jump (restore()).
  out.generator_phase = static_cast<std::uint8_t>(state_.phase);
  out.admittance_position_m = to_array(state_.admittance.position_m);
  out.admittance_velocity_mps = to_array(state_.admittance.velocity_mps);
  out.hold_point_m = to_array(state_.admittance.hold_point_m);
  out.filtered_force_n = to_array(state_.admittance.filtered_force_n);
  out.gated_impulse_ns = to_array(state_.admittance.gated_impulse_ns);
  out.landing_start_m = to_array(state_.landing_start_m);
  out.landing_replanned_step = state_.landing_replanned_step;
  return out;
}

void AdmittanceStage::reanchor(const msg::PlantState& state) {
  generator_.reanchor(state_, state.header.step, vec(state.position_m), vec(state.velocity_mps));
}

void AdmittanceStage::restore(const msg::Reference& m) {
  state_.phase = static_cast<control::MissionPhase>(std::min<int>(m.generator_phase, static_cast<int>(control::MissionPhase::landed)));
  state_.admittance.position_m = vec(m.admittance_position_m);
  state_.admittance.velocity_mps = vec(m.admittance_velocity_mps);
  state_.admittance.filtered_force_n = vec(m.filtered_force_n);
  state_.admittance.hold_point_m = vec(m.hold_point_m);
  state_.admittance.gated_impulse_ns = vec(m.gated_impulse_ns);
  state_.landing_start_m = vec(m.landing_start_m);
  state_.landing_replanned_step = m.landing_replanned_step;
}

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

void PositionStage::restore(const msg::PositionCtrlState& published) {
  controller_state_.kv_hat = vec(published.kv_hat);
  filter_state_.value = vec(published.filter_value_rad);
  filter_state_.rate = vec(published.filter_rate_radps);
  controller_state_.compensation_position_m = vec(published.compensation_position_m);
  controller_state_.compensation_velocity_mps = vec(published.compensation_velocity_mps);
}

msg::PositionCtrlState PositionStage::published_state(long long step) const {
  msg::PositionCtrlState st;
  st.header.step = step;
  st.kv_hat = to_array(controller_state_.kv_hat);
  st.filter_value_rad = to_array(filter_state_.value);
  st.filter_rate_radps = to_array(filter_state_.rate);
  st.compensation_position_m = to_array(controller_state_.compensation_position_m);
  st.compensation_velocity_mps = to_array(controller_state_.compensation_velocity_mps);
  return st;
}

msg::AttitudeSetpoint PositionStage::step(const msg::Reference& reference, const msg::PlantState& state) {
  control::PositionReference ref;
  ref.position_m = vec(reference.position_m);
  ref.velocity_mps = vec(reference.velocity_mps);
  ref.accel_mps2 = vec(reference.accel_mps2);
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

  out.thrust_n = pc.thrust_n;
  out.attitude_cmd_rad = to_array(cmd.value);
  out.attitude_rate_cmd_radps = to_array(cmd.rate);
  out.attitude_accel_cmd_radps2 = to_array(cmd.accel);
  out.attitude_des_rad = to_array(pc.attitude_des_rad);
  out.kv_hat = to_array(controller_state_.kv_hat);
  out.position_error_m = to_array(pc.position_error_m);
  return out;
}

// ---------------------------------------------------------------- attitude

AttitudeStage::AttitudeStage(const control::Params& params)
    : controller_(params.control.attitude, params.controller_model),
      allocation_(params.controller_model, params.control.allocation) {}

msg::WrenchCmd AttitudeStage::step(const msg::AttitudeSetpoint& setpoint, const msg::PlantState& state) const {
  control::FilteredCommand cmd;
  cmd.value = vec(setpoint.attitude_cmd_rad);
  cmd.rate = vec(setpoint.attitude_rate_cmd_radps);
  cmd.accel = vec(setpoint.attitude_accel_cmd_radps2);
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
