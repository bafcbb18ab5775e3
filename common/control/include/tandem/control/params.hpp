// Parameter structs of the control library. Plain data: loading and validation live in
// common/config; defaults here are the paper's Table I and ../docs/control.md's errata defaults.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

namespace tandem::control {

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;

inline constexpr double kPi = 3.14159265358979323846;

/// Rotor model: thrust k_f w^2, drag moment k_m w^2, speed limits (ERRATA E9).
struct RotorParams {
  double thrust_coeff_n_per_radps2 = 1.0e-5;    // k_f
  double moment_coeff_nm_per_radps2 = 1.6e-7;   // k_m
  double speed_min_radps = 100.0;
  double speed_max_radps = 1000.0;
};

/// Physical description of the whole aerial system. The plant and the controllers' model
/// each hold one of these (equal by default) so that model mismatch can be simulated.
struct VehicleParams {
  double gravity_mps2 = 9.81;
  double quad_mass_kg = 1.4;                     // m_qi
  double payload_mass_kg = 0.45;                 // m_p
  double payload_length_m = 2.2;                 // l_p, the beam lies along body y
  double arm_length_m = 0.225;                   // d
  /// rho_i: attachment point of UAV i relative to the system CoM, body frame (ERRATA E7).
  /// Its size is the number of quadrotors N (N >= 2).
  std::vector<Vec3> attachment_points_m{Vec3(0.0, 1.0, 0.0), Vec3(0.0, -1.0, 0.0)};
  /// Diagonal inertia I_s of the whole system; nullopt derives it from the geometry
  /// (quadrotors as point masses plus their own inertia, plus a uniform thin beam).
  std::optional<Vec3> inertia_kgm2 = Vec3(3.039, 0.051, 3.072);
  /// Each quadrotor's own inertia about its CoM (used only when inertia is derived). The default
  /// makes the derived inertia of the paper's two-UAV system equal Table I.
  Vec3 quad_inertia_kgm2 = Vec3(0.02875, 0.0255, 0.04525);
  double linear_drag_nspm = 55e-4;               // k_dl
  double angular_drag_nmsprad = 55e-4;           // k_dr (ERRATA E11)
  RotorParams rotor{};

  int uav_count() const { return static_cast<int>(attachment_points_m.size()); }
  /// m_s = N m_q + m_p
  double total_mass_kg() const { return uav_count() * quad_mass_kg + payload_mass_kg; }
  /// I_s: the given diagonal, or derived from the geometry.
  Vec3 total_inertia_kgm2() const {
    if (inertia_kgm2) return *inertia_kgm2;
    Vec3 inertia = Vec3::Zero();
    for (const Vec3& r : attachment_points_m) {
      inertia += quad_inertia_kgm2;
      inertia.x() += quad_mass_kg * (r.y() * r.y() + r.z() * r.z());
      inertia.y() += quad_mass_kg * (r.x() * r.x() + r.z() * r.z());
      inertia.z() += quad_mass_kg * (r.x() * r.x() + r.y() * r.y());
    }
    const double beam = payload_mass_kg * payload_length_m * payload_length_m / 12.0;
    inertia.x() += beam;
    inertia.z() += beam;
    return inertia;
  }
};

enum class PlantModel { paper, rigid_body };

/// Force-torque sensor model (one sensor per UAV attachment point).
struct SensorParams {
  /// Constant bias of each sensor, sensor frame; one entry per sensor (size N).
  std::vector<Vec3> force_bias_n{Vec3(0.35, -0.20, 0.50), Vec3(-0.25, 0.15, -0.40)};
  std::vector<Vec3> torque_bias_nm{Vec3(0.02, -0.01, 0.00), Vec3(-0.01, 0.02, 0.01)};
  double force_noise_std_n = 0.0;                 // white Gaussian noise per axis
  double torque_noise_std_nm = 0.0;
  std::uint64_t noise_seed = 1;
  /// Rotation of each sensor frame about body z relative to the body frame (size N).
  std::vector<double> mounting_yaw_rad{0.0, kPi};
};

/// A person's live push (tandem/human_force_cmd), applied by the plant in realtime on top of
/// the scenario's pulses (LivePush).
struct LivePushParams {
  bool enabled = true;
  double max_force_n = 20.0;      // a larger command is applied at this magnitude, along it
  double max_hold_s = 1.0;        // a longer hold is cut to this
};

/// The world the plant flies in (world::make_world, docs/worlds.md).
enum class PlantEngine {
  builtin,   // control::PlantDynamics (dynamics_model), RK4, built-in contact and readings
  dart,      // DART 6.12: a free beam with the quadrotors welded to it, the sensors the welds' wrenches
};

struct DartWorldParams {
  /// DART World steps per control period (semi-implicit Euler at dt / substeps).
  int substeps = 4;
  /// The landing gear's contact plane below the system's centre of mass: the ground lies this
  /// far below z = 0, so that the state's height is 0 at rest, as in the built-in world [m].
  double gear_height_m = 0.1;
  /// A compliant beam: two halves joined at the centre by a revolute joint about body x (the
  /// beam bends in its vertical plane) with this spring stiffness; nullopt: one rigid beam.
  std::optional<double> beam_stiffness_nm_per_rad;
  /// The hinge's damping (with a stiffness only).
  double beam_damping_nms_per_rad = 0.5;
  /// The payload's centre of mass displaced from where the geometry puts it (body frame), which
  /// the controllers' model does not know.
  Vec3 payload_com_offset_m = Vec3::Zero();
};

struct PlantParams {
  PlantEngine engine = PlantEngine::builtin;
  DartWorldParams dart{};
  PlantModel dynamics_model = PlantModel::paper;
  int integrator_substeps = 2;                    // RK4 sub-steps per control period
  VehicleParams vehicle{};
  SensorParams sensors{};
  LivePushParams live_push{};
};

/// K_v hat's adaptation law (ERRATA E3).
enum class AdaptationLaw {
  /// The paper's K_v hat' = B E_v^2 (eq. adaptation_law), clipped to kv_max when one is given.
  paper,
  /// The paper's law with projection onto [K_v hat(0), kv_max] and frozen while the output
  /// saturates (tilt or thrust limit, command filter limited) or the chain does not fly the
  /// vehicle: a disturbance the reference does not follow cannot wind it up (docs/control.md).
  robust,
};

struct PositionControlParams {
  Vec3 kp{18.0, 9.0, 18.0};                       // K_p
  Vec3 kv_initial{2.0, 2.0, 2.0};                 // K_v hat(0) (ERRATA E3)
  Vec3 beta{0.4, 0.4, 0.4};                       // B of eq. adaptation_law
  bool adaptation_enabled = true;
  AdaptationLaw adaptation_law = AdaptationLaw::robust;
  /// Projection bound (E3 revised). 3 = 1.5 K_v hat(0): K_v hat scales the loop's stiffness
  /// k_p k_v - 1 and damping k_v + k_p; above it the lateral (roll) loop asks for tilt faster
  /// than the beam's roll inertia follows (docs/control.md, "Saturation").
  std::optional<Vec3> kv_max = Vec3(3.0, 3.0, 3.0);
  double ep_sign = -1.0;                          // -1: the paper's -E_p; +1: textbook (E2)
  /// Robust law: natural frequency of the command-filter compensation's decay (critically
  /// damped), below the rate-limited tilt's large-signal bandwidth (docs/control.md).
  double compensation_natural_freq_radps = 1.0;
  double min_vertical_accel_g = 0.2;              // guard u_vz + g >= 0.2 g (E5)
  /// Clamp of |phi_d|, |theta_d| (E5 says 45 deg): 20 deg, below the agents' loss-of-control
  /// tilt (25 deg) with room for the command to settle, so the chain never asks for a tilt
  /// that the watchdog lands (docs/control.md, "Saturation").
  double max_tilt_rad = 20.0 * kPi / 180.0;
  double yaw_des_rad = 0.0;                       // psi_d
};

struct CommandFilterParams {
  double natural_freq_radps = 60.0;               // ERRATA E13
  double damping_ratio = 1.0;                     // critically damped
  /// Rate limit of Phi_c, every axis; 0: unlimited (the paper's filter). Half the agents'
  /// loss-of-control rate (2 rad/s): a command never asks for a rate that trips it.
  double max_rate_radps = 1.0;
  /// Acceleration limit of Phi_c per axis, as this share of what the rotors can give that axis
  /// at hover (Allocator::moment_authority / inertia); the rest is left to the feedback.
  /// 0: unlimited (the paper's filter).
  double accel_authority_fraction = 0.5;
};

struct AttitudeControlParams {
  Vec3 zeta{22.0, 30.0, 22.0};
  double epsilon = 2.0;
  double gamma = 5.0;
  double kappa1 = 85.0;
  double kappa2 = 55.0;
  double boundary_layer_radps = 0.5;              // Phi_b (E12); 0 gives the paper's sgn
  /// Ask only for moments the allocation can deliver at the commanded thrust
  /// (Allocator::moment_authority); false: the paper's unbounded U_m.
  bool saturation_aware = true;
};

struct AdmittanceParams {
  Vec3 virtual_mass_kg{0.95, 0.95, 0.95};         // M
  Vec3 virtual_damping_nspm{1.54, 1.54, 1.54};    // C
  Vec3 virtual_stiffness_npm{0.0, 0.0, 0.0};      // K (E11)
  double force_threshold_n = 1.0;                 // hard gate on |F| (E15)
  double force_lowpass_time_constant_s = 0.3;     // unit DC gain (E16)
};

struct AllocationParams {
  /// sigma_ij, 4 per UAV (size 4N); nullopt gives ERRATA E8's default per UAV
  /// (1/4, 1/(2 d^2), 1/(2 d^2), 1/(4 c^2)), c = k_m / k_f.
  std::optional<std::vector<double>> sigma{};
  double thrust_cap_fraction = 0.8;               // cap U_th at this x N*4 k_f w_max^2
};

struct BridgeParams {
  double tare_duration_s = 0.1;                   // averaging window at start (on the ground)
  double lowpass_time_constant_s = 0.0;           // 0: no filtering in the bridge
};

/// Freshness and failsafe (docs/failsafe.md).
struct FailsafeParams {
  int stale_after_periods = 3;                    // an input this many periods old is lost
  /// Realtime: never declare an input lost before this much wall time. The chain's latency on a
  /// shared 2-core machine reaches several milliseconds (docs/benchmarks.md); a false alarm
  /// costs a failsafe and a hand-back.
  double realtime_min_stale_ms = 50.0;
  int handback_fresh_inputs = 10;                 // consecutive fresh inputs before handing back
  double emergency_hold_s = 2.0;                  // agents' local controller: hold, then descend
  double emergency_descent_speed_mps = 0.4;       // <= 0.5 m/s
  double state_loss_hold_s = 0.5;                 // state lost: hold the last command this long
  double state_loss_ramp_s = 2.0;                 // then ramp the thrust down over this time
  int handback_blend_steps = 500;                 // bumpless: blend from local to chain command
  /// An input lost again within this time of its hand-back stays lost (a flapping link: 50 %
  /// dropped samples toggled the agents between their local controller and the chain, each on
  /// its own samples, every few periods); 0: never latch.
  double flap_latch_s = 5.0;
  /// Failsafes that bring the reference to rest (the agents' local controller, the position
  /// controller's coast) stop with at most this time constant (the admittance's M / C, 0.62 s,
  /// when shorter): from the 2 m/s of a push the admittance's own stop took 1.0-1.3 m.
  double stop_time_constant_s = 0.62;
  /// Loss-of-control watchdog of the agents (e.g. too much delay in the loop): above either
  /// limit the chain no longer flies the vehicle and the agents land on their local controller.
  double watchdog_max_tilt_deg = 25.0;
  double watchdog_max_body_rate_radps = 2.0;
};

struct ControlParams {
  double rate_hz = 1000.0;                        // outer and inner loops
  PositionControlParams position{};
  CommandFilterParams command_filter{};
  AttitudeControlParams attitude{};
  AdmittanceParams admittance{};
  AllocationParams allocation{};
  BridgeParams bridge{};
  FailsafeParams failsafe{};
  double dt_s() const { return 1.0 / rate_hz; }
  /// Periods after which an input is lost in the given timing mode.
  int stale_after_periods(bool realtime) const {
    if (!realtime) return failsafe.stale_after_periods;
    const int floor_periods = static_cast<int>(std::ceil(failsafe.realtime_min_stale_ms * rate_hz / 1000.0));
    return std::max(failsafe.stale_after_periods, floor_periods);
  }
};

/// Everything a run needs besides the scenario.
struct Params {
  PlantParams plant{};
  VehicleParams controller_model{};               // what the controllers believe
  ControlParams control{};
};

}  // namespace tandem::control
