// The DART world (docs/worlds.md): DART 6.12, Featherstone dynamics with contact, built from
// config/default.yaml's geometry. One kinematic tree: the beam is the root on a FreeJoint, each
// quadrotor a body welded to it at its attachment point. Each rotor's thrust and drag torque
// act on its quadrotor at the rotor's position; aerodynamic drag, the person's force and
// gravity on the system; the landing gear meets a ground plane through DART's collision
// detection. The force-torque sensors are what the weld joints carry.
//
// DART's headers stay in this file (include what is used: dart/dart.hpp needs a package the
// DART packages do not depend on, DART-NOTES).
#include <dart/config.hpp>
#include <dart/collision/CollisionResult.hpp>
#include <dart/collision/dart/DARTCollisionDetector.hpp>
#include <dart/constraint/ConstraintSolver.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/RevoluteJoint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/simulation/World.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "tandem/control/euler.hpp"
#include "tandem/world/world.hpp"

namespace tandem::world {
namespace {

using dart::dynamics::BodyNode;
using dart::dynamics::Frame;
using dart::dynamics::WeldJoint;

std::string text(const Vec3& v) {
  std::ostringstream out;
  out << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return out.str();
}

/// The inertia of a point mass at r about the origin (parallel-axis term).
Eigen::Matrix3d point_inertia(double mass, const Vec3& r) {
  return mass * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
}

/// Z-Y-X Euler angles (phi, theta, psi) of R = Rz(psi) Ry(theta) Rx(phi).
Vec3 euler_zyx(const Eigen::Matrix3d& R) {
  return {std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0))};
}

/// Rotor j of a quadrotor (the mixer's plus layout): its position in the quadrotor's frame and
/// the sign of its drag torque about body z (rotors 1 and 3: +z).
struct Rotor {
  Vec3 position_m;
  double torque_sign;
};

class DartWorld final : public World {
 public:
  DartWorld(const control::Params& params, const Vec3& initial_position_m)
      : vehicle_params_(params.plant.vehicle), n_(params.plant.vehicle.uav_count()) {
    const control::VehicleParams& v = vehicle_params_;
    const double dt = params.control.dt_s();
    substeps_ = params.plant.dart.substeps;
    world_ = dart::simulation::World::create("tandem");
    world_->setGravity(Eigen::Vector3d(0.0, 0.0, -v.gravity_mps2));
    world_->setTimeStep(dt / substeps_);
    world_->getConstraintSolver()->setCollisionDetector(dart::collision::DARTCollisionDetector::create());

    const double d = v.arm_length_m;
    rotors_ = {Rotor{{d, 0.0, 0.0}, 1.0}, Rotor{{0.0, d, 0.0}, -1.0}, Rotor{{-d, 0.0, 0.0}, 1.0},
               Rotor{{0.0, -d, 0.0}, -1.0}};

    // The beam's frame is the system's: its origin the system's centre of mass (attachment
    // points are given from it), so the beam's own centre of mass lies where the quadrotors'
    // moment about it vanishes.
    Vec3 quad_moment = Vec3::Zero();
    for (const Vec3& rho : v.attachment_points_m) quad_moment += v.quad_mass_kg * rho;
    if (!(v.payload_mass_kg > 0.0)) {
      throw std::invalid_argument("plant.payload_mass_kg = " + std::to_string(v.payload_mass_kg) +
                                  ": the DART world needs a beam of positive mass");
    }
    const Vec3 beam_com = -quad_moment / v.payload_mass_kg;
    const auto& dart_params = params.plant.dart;

    // The beam gets what the system's inertia I_s leaves once the quadrotors (their own inertia
    // and their mass at rho_i) and its mass at its centre are taken: the DART system then has
    // the built-in world's inertia exactly (config/default.yaml derives I_s so).
    const Vec3 total = v.total_inertia_kgm2();
    Eigen::Matrix3d rest = total.asDiagonal();
    for (const Vec3& rho : v.attachment_points_m) {
      rest -= Eigen::Matrix3d(v.quad_inertia_kgm2.asDiagonal()) + point_inertia(v.quad_mass_kg, rho);
    }
    rest -= point_inertia(v.payload_mass_kg, beam_com);
    const double scale = total.maxCoeff();
    for (int a = 0; a < 3; ++a) {
      if (rest(a, a) < -1e-9 * scale) {
        throw std::invalid_argument("plant.inertia_kgm2 = " + text(total) + ": axis " + std::to_string(a) +
                                    " is below what the quadrotors alone have (quad_inertia_kgm2 and quad_mass_kg "
                                    "at attachment_points_m), expected at least that: the DART world gives the beam the rest");
      }
      // A thin beam has (next to) no inertia about its own axis; DART needs a positive one.
      rest(a, a) = std::max(rest(a, a), 1e-6 * scale);
    }

    vehicle_ = dart::dynamics::Skeleton::create("vehicle");
    auto [free, beam] = vehicle_->createJointAndBodyNodePair<dart::dynamics::FreeJoint>();
    free->setName("beam_free_joint");
    beam_ = beam;
    // The payload's centre of mass where the geometry puts it, displaced by what the
    // controllers do not know (plant.dart.payload_com_offset_m).
    const Vec3 offset = dart_params.payload_com_offset_m;
    if (!dart_params.beam_stiffness_nm_per_rad) {
      beam->setName("beam");
      beam->setMass(v.payload_mass_kg);
      beam->setLocalCOM(beam_com + offset);
      beam->setMomentOfInertia(rest(0, 0), rest(1, 1), rest(2, 2), rest(0, 1), rest(0, 2), rest(1, 2));
    } else {
      // A compliant beam: two halves along body y joined at the centre by a revolute spring
      // about body x. Each half has half the mass at a quarter length out, and half of the
      // beam's inertia less its own parallel-axis term: at rest the halves are the rigid beam.
      if (beam_com.norm() > 1e-9) {
        throw std::invalid_argument("plant.dart.beam_stiffness_nm_per_rad: a compliant beam needs the payload centred "
                                    "between the attachment points (its centre of mass at the system's, now " +
                                    text(beam_com) + "): expected symmetric attachment_points_m");
      }
      const double half_mass = v.payload_mass_kg / 2.0;
      const double quarter = v.payload_length_m / 4.0;
      const auto half_inertia = [&](BodyNode* half) {
        const Eigen::Matrix3d own = rest / 2.0 - point_inertia(half_mass, Vec3(0.0, quarter, 0.0));
        half->setMomentOfInertia(std::max(own(0, 0), 1e-6 * scale), std::max(own(1, 1), 1e-6 * scale),
                                 std::max(own(2, 2), 1e-6 * scale));
      };
      beam->setName("beam_a");
      beam->setMass(half_mass);
      beam->setLocalCOM(Vec3(0.0, quarter, 0.0) + offset);
      half_inertia(beam);
      auto [hinge, other] = vehicle_->createJointAndBodyNodePair<dart::dynamics::RevoluteJoint>(beam);
      hinge->setName("beam_hinge");
      hinge->setAxis(Eigen::Vector3d::UnitX());
      hinge->setSpringStiffness(0, *dart_params.beam_stiffness_nm_per_rad);
      hinge->setDampingCoefficient(0, dart_params.beam_damping_nms_per_rad);
      hinge->setRestPosition(0, 0.0);
      other->setName("beam_b");
      other->setMass(half_mass);
      other->setLocalCOM(Vec3(0.0, -quarter, 0.0) + offset);
      half_inertia(other);
      hinge_ = hinge;
      other_half_ = other;
    }

    const double gear = params.plant.dart.gear_height_m;
    for (int i = 0; i < n_; ++i) {
      const std::string name = "uav" + std::to_string(i + 1);
      // On a compliant beam, each quadrotor is welded to the half it sits on.
      BodyNode* half = other_half_ && v.attachment_points_m[static_cast<std::size_t>(i)].y() < 0.0 ? other_half_ : beam;
      auto [weld, quad] = vehicle_->createJointAndBodyNodePair<WeldJoint>(half);
      weld->setName(name + "_weld");
      quad->setName(name);
      Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
      at.translation() = v.attachment_points_m[static_cast<std::size_t>(i)];
      weld->setTransformFromParentBodyNode(at);
      quad->setMass(v.quad_mass_kg);
      quad->setMomentOfInertia(v.quad_inertia_kgm2.x(), v.quad_inertia_kgm2.y(), v.quad_inertia_kgm2.z());
      // The landing gear: a skid plate whose underside lies gear_height_m below the quadrotor.
      auto plate = std::make_shared<dart::dynamics::BoxShape>(Eigen::Vector3d(2.0 * d, 2.0 * d, 0.02));
      auto* shape = quad->createShapeNodeWith<dart::dynamics::CollisionAspect, dart::dynamics::DynamicsAspect>(plate);
      shape->setName(name + "_gear");
      Eigen::Isometry3d below = Eigen::Isometry3d::Identity();
      below.translation() = Vec3(0.0, 0.0, -gear + 0.01);
      shape->setRelativeTransform(below);
      shape->getDynamicsAspect()->setRestitutionCoeff(0.0);
      welds_.push_back(weld);
      quads_.push_back(quad);
    }

    // The ground: a fixed slab whose top lies gear_height_m below z = 0, so that the system's
    // centre of mass rests at height 0, as in the built-in world.
    ground_ = dart::dynamics::Skeleton::create("ground");
    auto [fixed, slab] = ground_->createJointAndBodyNodePair<WeldJoint>();
    fixed->setName("ground_weld");
    slab->setName("ground_slab");
    auto box = std::make_shared<dart::dynamics::BoxShape>(Eigen::Vector3d(1000.0, 1000.0, 1.0));
    auto* ground_shape = slab->createShapeNodeWith<dart::dynamics::CollisionAspect, dart::dynamics::DynamicsAspect>(box);
    ground_shape->setName("ground_shape");
    Eigen::Isometry3d slab_at = Eigen::Isometry3d::Identity();
    slab_at.translation() = Vec3(0.0, 0.0, -gear - 0.5);
    fixed->setTransformFromParentBodyNode(slab_at);
    ground_->setMobile(false);

    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.translation() = Vec3(initial_position_m.x(), initial_position_m.y(), initial_position_m.z());
    free->setTransform(start);
    world_->addSkeleton(vehicle_);
    world_->addSkeleton(ground_);

    // On the ground, the vehicle settles on its gear (rotors still) before the first step, so
    // that the first readings are what the welds carry at rest.
    if (initial_position_m.z() <= 0.0) {
      for (int k = 0; k < 10 * substeps_; ++k) world_->step();
    }
    read_state();
  }

  const control::RigidBodyState& state() const override { return state_; }
  Vec3 euler_rates() const override { return euler_rates_; }
  Vec3 body_rates() const override { return state_.angular_rate_radps; }

  void accelerations(const Vec3&, Vec3& accel_mps2, Vec3& angular_accel_radps2) const override {
    // The engine's own accelerations of its last step (contact included): the readings below
    // come from the same step.
    accel_mps2 = vehicle_->getCOMLinearAcceleration();
    const double half_bend = hinge_ ? hinge_->getPosition(0) / 2.0 : 0.0;
    const double half_bend_accel = hinge_ ? hinge_->getAcceleration(0) / 2.0 : 0.0;
    angular_accel_radps2 = Eigen::AngleAxisd(half_bend, Vec3::UnitX()).toRotationMatrix().transpose() *
                           (beam_->getAngularAcceleration(Frame::World(), beam_) + Vec3(half_bend_accel, 0.0, 0.0));
  }

  void sensor_wrenches(const Vec3&, const Vec3&, std::span<Vec3> force_body_n, std::span<Vec3> torque_body_nm) const override {
    // What weld i transmitted from the quadrotor to the beam in the last step, at the
    // attachment point in the beam's axes (the joint frame: the quadrotor's frame, welded
    // without rotation), as [torque; force]. DART's "wrench to the child body node" is the
    // child's body force, which its forward dynamics compute as what the child transmits
    // through its parent joint: at hover it is the payload's weight share, upward (checked
    // against Newton by world_dart_test; "to the parent" is its negative).
    for (int i = 0; i < n_; ++i) {
      const Eigen::Vector6d w = welds_[static_cast<std::size_t>(i)]->getWrenchToChildBodyNode();
      force_body_n[static_cast<std::size_t>(i)] = w.tail<3>();
      torque_body_nm[static_cast<std::size_t>(i)] = w.head<3>();
    }
  }

  void step(std::span<const Vec4> rotor_speeds_radps, const Vec3& human_force_n, double) override {
    const auto& rotor = vehicle_params_.rotor;
    for (int s = 0; s < substeps_; ++s) {
      // World::step() clears the external forces after each step: set them before each.
      for (int i = 0; i < n_; ++i) {
        BodyNode* quad = quads_[static_cast<std::size_t>(i)];
        const Vec4& w = rotor_speeds_radps[static_cast<std::size_t>(i)];
        for (int j = 0; j < 4; ++j) {
          const double squared = w(j) * w(j);
          quad->addExtForce(Vec3(0.0, 0.0, rotor.thrust_coeff_n_per_radps2 * squared), rotors_[static_cast<std::size_t>(j)].position_m,
                            /*isForceLocal=*/true, /*isOffsetLocal=*/true);
          quad->addExtTorque(Vec3(0.0, 0.0, rotors_[static_cast<std::size_t>(j)].torque_sign * rotor.moment_coeff_nm_per_radps2 * squared),
                             /*isLocal=*/true);
        }
      }
      // Aerodynamic drag as in the built-in model: -k_dl v through the system's centre of mass
      // (world), -k_dr w about the body axes. It acts on the quadrotors (shared equally, each
      // share applied at the system's centre, which lies at -rho_i in quadrotor i's frame), not
      // on the beam: the sensors then carry what the built-in readings carry, the payload's
      // weight and inertia and the push.
      const Vec3 drag = -vehicle_params_.linear_drag_nspm * vehicle_->getCOMLinearVelocity() / n_;
      const Vec3 angular_drag = -vehicle_params_.angular_drag_nmsprad * beam_->getAngularVelocity(Frame::World(), beam_) / n_;
      for (int i = 0; i < n_; ++i) {
        BodyNode* quad = quads_[static_cast<std::size_t>(i)];
        quad->addExtForce(drag, -vehicle_params_.attachment_points_m[static_cast<std::size_t>(i)], /*isForceLocal=*/false,
                          /*isOffsetLocal=*/true);
        quad->addExtTorque(angular_drag, /*isLocal=*/true);
      }
      // The person's force at the grip, the system's centre (the beam's origin).
      beam_->addExtForce(human_force_n, Vec3::Zero(), /*isForceLocal=*/false, /*isOffsetLocal=*/true);
      world_->step();
    }
    read_state();
  }

 private:
  void read_state() {
    // The system's frame: the beam's, or on a compliant beam the frame halfway between its
    // halves (the first half's turned by half the hinge's angle).
    const double half_bend = hinge_ ? hinge_->getPosition(0) / 2.0 : 0.0;
    const Eigen::Matrix3d bend = Eigen::AngleAxisd(half_bend, Vec3::UnitX()).toRotationMatrix();
    const Eigen::Isometry3d pose = beam_->getWorldTransform();
    state_.position_m = vehicle_->getCOM();
    state_.velocity_mps = vehicle_->getCOMLinearVelocity();
    Vec3 attitude = euler_zyx(pose.linear() * bend);
    // The yaw goes on past +-pi, as the built-in world's integrated angle does.
    attitude.z() = previous_yaw_ + std::remainder(attitude.z() - previous_yaw_, 2.0 * M_PI);
    previous_yaw_ = attitude.z();
    state_.attitude_rad = attitude;
    const double half_bend_rate = hinge_ ? hinge_->getVelocity(0) / 2.0 : 0.0;
    state_.angular_rate_radps =
        bend.transpose() * (beam_->getAngularVelocity(Frame::World(), beam_) + Vec3(half_bend_rate, 0.0, 0.0));
    state_.on_ground = world_->getLastCollisionResult().getNumContacts() > 0;
    euler_rates_ = control::euler_rates_zyx(attitude, state_.angular_rate_radps);
  }

  control::VehicleParams vehicle_params_;
  int n_;
  int substeps_ = 1;
  std::vector<Rotor> rotors_;
  dart::simulation::WorldPtr world_;
  dart::dynamics::SkeletonPtr vehicle_, ground_;
  BodyNode* beam_ = nullptr;                         // the beam, or its first half
  BodyNode* other_half_ = nullptr;                   // a compliant beam's second half
  dart::dynamics::RevoluteJoint* hinge_ = nullptr;   // and the spring between them
  std::vector<WeldJoint*> welds_;
  std::vector<BodyNode*> quads_;
  control::RigidBodyState state_;
  Vec3 euler_rates_ = Vec3::Zero();
  double previous_yaw_ = 0.0;
};

}  // namespace

std::string describe_dart(const control::Params& params) {
  const auto& d = params.plant.dart;
  std::string out = std::string("DART ") + DART_VERSION + " (" + std::to_string(d.substeps) + " substeps";
  if (d.beam_stiffness_nm_per_rad) {
    std::ostringstream k;
    k << *d.beam_stiffness_nm_per_rad;
    out += ", compliant beam " + k.str() + " N m/rad";
  }
  if (d.payload_com_offset_m.norm() > 0.0) out += ", payload centre of mass offset " + text(d.payload_com_offset_m) + " m";
  return out + ")";
}

std::unique_ptr<World> make_dart_world(const control::Params& params, const Vec3& initial_position_m) {
  return std::make_unique<DartWorld>(params, initial_position_m);
}

}  // namespace tandem::world
