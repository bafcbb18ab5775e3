// The mission reference: quintic take-off, then the admittance generator around the hold point
// R_d = (x0, y0, takeoff altitude), then an optional quintic landing, then landed.
#pragma once

#include <cstdint>

#include "tandem/control/admittance.hpp"
#include "tandem/control/profiles.hpp"
#include "tandem/control/scenario.hpp"
#include "tandem/msg/enums.hpp"

namespace tandem::control {

/// The IDL's tandem::MissionPhase (Reference.phase).
using MissionPhase = msg::MissionPhase;

struct ReferenceState {
  MissionPhase phase = MissionPhase::ground;
  AdmittanceState admittance{};
  Vec3 landing_start_m = Vec3::Zero();   // reference position when landing began
  long long landing_replanned_step = -1; // the landing's height profile starts here (re-anchored), -1: the scenario's
};

struct ReferenceOutput {
  MissionPhase phase = MissionPhase::ground;
  Vec3 position_m = Vec3::Zero();
  Vec3 velocity_mps = Vec3::Zero();
  Vec3 accel_mps2 = Vec3::Zero();
  Vec3 gated_force_n = Vec3::Zero();     // the force the admittance took this step
};

class ReferenceGenerator {
 public:
  ReferenceGenerator(const Scenario& scenario, const AdmittanceParams& params, double dt_s);
  ReferenceState initial_state() const;
  /// Reference of control step k for the measured human force of step k, and the advance of
  /// the state to step k + 1. The human force is taken only in the interactive phase; during
  /// landing x and y follow the admittance with zero force (coming smoothly to rest) and z
  /// descends on a quintic to slightly below the ground.
  ReferenceOutput step(ReferenceState& state, long long step, const Vec3& measured_force_n) const;
  /// Bumpless re-entry after a failsafe: while the chain is not flying the vehicle (the agents'
  /// local emergency controllers are), the admittance follows the measured motion instead of
  /// integrating a force nobody acts on, so that the chain's reference equals the vehicle's
  /// state when control is handed back. The admittance part is re-anchored (interactive
  /// phase; x and y while landing), and while landing the landing's height profile starts
  /// again at `step` from the measured height, with the landing's whole duration (a failsafe
  /// that held the height meanwhile would otherwise hand back a reference far below the
  /// vehicle, or a steeper one). Take-off runs on the clock. The hold point R_d and the
  /// filtered force are kept: the failsafes follow the person with the same force, so the
  /// returning chain continues the push they flew.
  void reanchor(ReferenceState& state, long long step, const Vec3& position_m, const Vec3& velocity_mps) const;

 private:
  Scenario scenario_;
  Admittance admittance_;
  double dt_;
  long long takeoff_end_step_;
  long long landing_start_step_;   // -1 without landing
  long long landing_end_step_;
};

}  // namespace tandem::control
