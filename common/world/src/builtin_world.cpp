// The built-in world: the plant model of common/control, exactly as the plant flew it before
// worlds had an interface (the same operations in the same order: the same trajectory bytes).
#include <stdexcept>

#include "tandem/world/world.hpp"

namespace tandem::world {
namespace {

class BuiltinWorld final : public World {
 public:
  BuiltinWorld(const control::Params& params, const Vec3& initial_position_m)
      : dynamics_(params.plant.vehicle, params.plant.dynamics_model),
        sensors_(params.plant.vehicle, params.plant.sensors),
        substeps_(params.plant.integrator_substeps) {
    state_.position_m = initial_position_m;
    state_.on_ground = true;
  }

  const control::RigidBodyState& state() const override { return state_; }
  Vec3 euler_rates() const override { return dynamics_.euler_rates(state_); }
  Vec3 body_rates() const override { return dynamics_.body_rates(state_); }

  void accelerations(const Vec3& human_force_n, Vec3& accel_mps2, Vec3& angular_accel_radps2) const override {
    // The previous step's wrench still acts, the human force of this step has begun. Resting
    // on the ground, the system does not accelerate.
    if (state_.on_ground) {
      accel_mps2.setZero();
      angular_accel_radps2.setZero();
      return;
    }
    const control::StateDerivative d = dynamics_.derivative(state_, input(human_force_n));
    accel_mps2 = d.accel_mps2;
    angular_accel_radps2 = d.angular_accel_radps2;
  }

  void sensor_wrenches(const Vec3& human_force_n, const Vec3& accel_mps2, std::span<Vec3> force_body_n,
                       std::span<Vec3> torque_body_nm) const override {
    // Each UAV carries an equal share of what the payload's translational dynamics need
    // (docs/sensors.md): the sensor model's own.
    sensors_.carried(state_.attitude_rad, accel_mps2, human_force_n, force_body_n, torque_body_nm);
  }

  void step(std::span<const Vec4> rotor_speeds_radps, const Vec3& human_force_n, double dt_s) override {
    applied_wrench_ = dynamics_.wrench_from_rotor_speeds(rotor_speeds_radps);
    dynamics_.step(state_, input(human_force_n), dt_s, substeps_);
  }

 private:
  control::PlantInput input(const Vec3& human_force_n) const {
    control::PlantInput in;
    in.thrust_n = applied_wrench_(0);
    in.moment_nm = applied_wrench_.tail<3>();
    in.human_force_n = human_force_n;
    return in;
  }

  control::PlantDynamics dynamics_;
  control::ForceSensorModel sensors_;
  int substeps_;
  control::RigidBodyState state_;
  Vec4 applied_wrench_ = Vec4::Zero();   // of the previous step, still acting at t_k
};

}  // namespace

std::unique_ptr<World> make_builtin_world(const control::Params& params, const Vec3& initial_position_m) {
  return std::make_unique<BuiltinWorld>(params, initial_position_m);
}

std::string describe_dart(const control::Params& params);   // dart_world.cpp

std::string describe(const control::Params& params) {
  if (params.plant.engine == control::PlantEngine::dart) return describe_dart(params);
  const char* model = params.plant.dynamics_model == control::PlantModel::paper ? "paper model" : "rigid-body model";
  return std::string("builtin (") + model + ", RK4 x" + std::to_string(params.plant.integrator_substeps) + ")";
}

std::unique_ptr<World> make_world(const control::Params& params, const Vec3& initial_position_m) {
  switch (params.plant.engine) {
    case control::PlantEngine::builtin: return make_builtin_world(params, initial_position_m);
    case control::PlantEngine::dart: return make_dart_world(params, initial_position_m);
  }
  throw std::invalid_argument("plant.engine: expected builtin or dart");
}

}  // namespace tandem::world
