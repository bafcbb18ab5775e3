// The world the plant flies in, behind one interface (docs/worlds.md): the built-in model of
// common/control (control::PlantDynamics, control::ForceSensorModel's synthesized readings) or a
// physics engine nobody here wrote (DART: the beam a free body, each quadrotor welded to it,
// the force-torque sensors the weld joints' transmitted wrenches, ground contact by collision).
// Chosen by plant.engine. The plant's clock, record and state store do not depend on which.
#pragma once

#include <memory>
#include <span>
#include <string>

#include "tandem/control/force_sensing.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/plant_dynamics.hpp"

namespace tandem::world {

using control::Vec3;
using control::Vec4;

class World {
 public:
  virtual ~World() = default;

  /// The system's state now: the centre of mass's position and velocity (world frame), the
  /// attitude (Z-Y-X Euler angles of the beam), the rates, on the ground or not.
  virtual const control::RigidBodyState& state() const = 0;
  virtual Vec3 euler_rates() const = 0;
  virtual Vec3 body_rates() const = 0;

  /// What an IMU at the centre of mass measures now (world-frame linear acceleration, body
  /// angular acceleration), with `human_force_n` acting from this step on (the built-in world:
  /// zero while resting on the ground; DART: the engine's accelerations of its last step).
  virtual void accelerations(const Vec3& human_force_n, Vec3& accel_mps2, Vec3& angular_accel_radps2) const = 0;

  /// Every sensor's bias-free, noise-free wrench now, body frame: the force UAV i exerts on the
  /// payload and the moment (control::ForceSensorModel::measured adds the rest). `accel_mps2`
  /// is accelerations()'s, for a world that derives the readings from the motion.
  virtual void sensor_wrenches(const Vec3& human_force_n, const Vec3& accel_mps2, std::span<Vec3> force_body_n,
                               std::span<Vec3> torque_body_nm) const = 0;

  /// Flies one control period with each UAV's rotor speeds (already within the rotor limits)
  /// and the human force at the grip, both held over the period.
  virtual void step(std::span<const Vec4> rotor_speeds_radps, const Vec3& human_force_n, double dt_s) = 0;
};

/// What flies the plant, for summary.json `world`: "builtin (paper model, RK4 x2)" or
/// "DART 6.12.1 (4 substeps)" (the engine library's own version).
std::string describe(const control::Params& params);

/// The world plant.engine names, at `initial_position_m`, resting on the ground. Throws
/// std::invalid_argument naming the parameter a world cannot be built from.
std::unique_ptr<World> make_world(const control::Params& params, const Vec3& initial_position_m);

/// The built-in world: control::PlantDynamics (plant.dynamics_model) with RK4 and
/// plant.integrator_substeps, the built-in ground contact, the readings synthesized from the
/// payload's translational dynamics (control::ForceSensorModel).
std::unique_ptr<World> make_builtin_world(const control::Params& params, const Vec3& initial_position_m);

/// The DART world (world/dart_world.cpp).
std::unique_ptr<World> make_dart_world(const control::Params& params, const Vec3& initial_position_m);

}  // namespace tandem::world
