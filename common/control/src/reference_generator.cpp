#include "parameter_error.hpp"
#include "tandem/control/reference_generator.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

[[noreturn]] void reject(const std::string& name, double value, const char* expected) {
  detail::reject_parameter("ReferenceGenerator", name, value, expected);
}

const Scenario& validated(const Scenario& s, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) reject("dt_s", dt_s, "> 0 and finite");
  if (!(s.takeoff.duration_s >= 0.0) || !std::isfinite(s.takeoff.duration_s))
    reject("takeoff.duration_s", s.takeoff.duration_s, ">= 0 and finite");
  if (!std::isfinite(s.takeoff.altitude_m))
    reject("takeoff.altitude_m", s.takeoff.altitude_m, "finite");
  if (!s.initial_position_m.allFinite())
    reject("initial_position_m (a component)", s.initial_position_m.norm(), "finite");
  if (s.landing) {
    if (!(s.landing->duration_s >= 0.0) || !std::isfinite(s.landing->duration_s))
      reject("landing.duration_s", s.landing->duration_s, ">= 0 and finite");
    if (!std::isfinite(s.landing->start_s))
      reject("landing.start_s", s.landing->start_s, "finite");
    if (!(s.landing->target_below_ground_m >= 0.0) || !std::isfinite(s.landing->target_below_ground_m))
      reject("landing.target_below_ground_m", s.landing->target_below_ground_m, ">= 0 and finite");
  }
  return s;
}

}  // namespace

ReferenceGenerator::ReferenceGenerator(const Scenario& scenario, const AdmittanceParams& params,
                                       double dt_s)
    : scenario_(validated(scenario, dt_s)), admittance_(params, dt_s), dt_(dt_s) {
  // Every phase boundary is a whole step so that the sequence is exact and deterministic.
  takeoff_end_step_ = std::llround(scenario_.takeoff.duration_s / dt_);
  landing_start_step_ = -1;
  landing_end_step_ = -1;
  if (scenario_.landing) {
    landing_start_step_ = std::llround(scenario_.landing->start_s / dt_);
    if (landing_start_step_ < takeoff_end_step_)
      reject("landing.start_s", scenario_.landing->start_s,
             ">= takeoff.duration_s (landing may only begin after take-off)");
    landing_end_step_ = landing_start_step_ + std::llround(scenario_.landing->duration_s / dt_);
  }
}

ReferenceState ReferenceGenerator::initial_state() const {
  ReferenceState state;
  state.phase = MissionPhase::ground;
  const Vec3& p0 = scenario_.initial_position_m;
  state.admittance = Admittance::at_rest(Vec3(p0.x(), p0.y(), scenario_.takeoff.altitude_m));
  state.landing_start_m = Vec3::Zero();
  return state;
}

ReferenceOutput ReferenceGenerator::step(ReferenceState& state, long long step,
                                         const Vec3& measured_force_n) const {
  const Vec3& p0 = scenario_.initial_position_m;
  const double ground_z = p0.z();
  ReferenceOutput out;

  if (step < 0) {
    // Before the mission starts: resting where the vehicle stands.
    state.phase = MissionPhase::ground;
    out.phase = state.phase;
    out.position_m = p0;
    return out;
  }

  if (step < takeoff_end_step_) {
    // E18: quintic climb over the rounded take-off duration, x and y held.
    const ProfilePoint z = quintic(static_cast<double>(step) * dt_,
                                   static_cast<double>(takeoff_end_step_) * dt_, p0.z(),
                                   scenario_.takeoff.altitude_m);
    state.phase = MissionPhase::takeoff;
    out.phase = state.phase;
    out.position_m = Vec3(p0.x(), p0.y(), z.value);
    out.velocity_mps = Vec3(0.0, 0.0, z.rate);
    out.accel_mps2 = Vec3(0.0, 0.0, z.accel);
    return out;
  }

  if (landing_start_step_ >= 0 && step >= landing_start_step_) {
    if (state.phase != MissionPhase::landing && state.phase != MissionPhase::landed) {
      state.landing_start_m = state.admittance.position_m;
    }
    // The human force is ignored from here on, but x and y keep following the admittance with
    // zero input, so that a reference still moving when landing begins comes smoothly to rest:
    // a step to zero velocity would ask for a tilt step the rotors cannot deliver.
    out.position_m = state.admittance.position_m;
    out.velocity_mps = state.admittance.velocity_mps;
    out.accel_mps2 = admittance_.acceleration(state.admittance);
    admittance_.advance(state.admittance, Vec3::Zero());
    // z descends to a target slightly below the ground, so that the system really touches down
    // (the overdamped altitude loop would otherwise only approach z = 0) while still slow.
    const double target_z = ground_z - scenario_.landing->target_below_ground_m;
    const long long start = state.landing_replanned_step >= 0 ? state.landing_replanned_step : landing_start_step_;
    const long long end = start + (landing_end_step_ - landing_start_step_);
    if (step < end) {
      const ProfilePoint z = quintic(static_cast<double>(step - start) * dt_,
                                     static_cast<double>(end - start) * dt_,
                                     state.landing_start_m.z(), target_z);
      state.phase = MissionPhase::landing;
      out.position_m.z() = z.value;
      out.velocity_mps.z() = z.rate;
      out.accel_mps2.z() = z.accel;
    } else {
      state.phase = MissionPhase::landed;
      out.position_m.z() = target_z;
      out.velocity_mps.z() = 0.0;
      out.accel_mps2.z() = 0.0;
    }
    out.phase = state.phase;
    return out;
  }

  if (state.phase != MissionPhase::interactive) {
    // Entering the interactive phase: at rest at the hold point R_d (E14, E18).
    state.admittance =
        Admittance::at_rest(Vec3(p0.x(), p0.y(), scenario_.takeoff.altitude_m));
    state.phase = MissionPhase::interactive;
  }
  out.phase = state.phase;
  out.position_m = state.admittance.position_m;
  out.velocity_mps = state.admittance.velocity_mps;
  out.accel_mps2 = admittance_.acceleration(state.admittance);
  out.gated_force_n = admittance_.gate(measured_force_n);
  admittance_.advance(state.admittance, measured_force_n);
  return out;
}

void ReferenceGenerator::reanchor(ReferenceState& state, long long step, const Vec3& position_m,
                                  const Vec3& velocity_mps) const {
  if (state.phase != MissionPhase::interactive && state.phase != MissionPhase::landing) return;
  if (!position_m.allFinite() || !velocity_mps.allFinite()) return;   // keep the last good state
  state.admittance.position_m = position_m;
  state.admittance.velocity_mps = velocity_mps;
  // The filtered force is kept: the failsafes follow the person with the admittance's model
  // and the same force, so the returning chain continues the push they flew. (While the local
  // controller held against the person, a kept force asked the returning chain for the whole
  // push's acceleration at once, and it restarted from zero.)
  if (state.phase == MissionPhase::landing) {
    // The landing's height profile again from here, at rest at the measured height.
    state.landing_start_m.z() = position_m.z();
    state.landing_replanned_step = step;
  }
}

}  // namespace tandem::control
