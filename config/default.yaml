# Tandem default parameters: every key, with the paper's symbol and the unit.
#
# Loading this file gives exactly the defaults of tandem::control::Params (the paper's Table I
# plus the choices of docs ERRATA). A parameter file is an overlay: a key it omits keeps its
# default, but an unknown key, a missing list element, a wrong type, a non-finite number or an
# out-of-range value is an error naming the key. After the file, each `--set dotted.key=value`
# is applied in order (the value is YAML: --set plant.attachment_points_m=[[0,1,0],[0,-1,0]]).
# Angles are written in degrees and held in radians.

plant:
  # The world (docs/worlds.md): builtin (dynamics_model below, RK4) | dart (DART 6.12: a free
  # beam with each quadrotor welded to it; the sensors read the welds' wrenches; ground contact
  # by collision; full rigid-body dynamics whatever dynamics_model says)
  engine: builtin
  dart:
    substeps: 4                    # DART steps per control period (semi-implicit Euler), integer 1..1000
    gear_height_m: 0.1             # landing gear's contact plane below the centre of mass [m]
    # Beyond the paper: a compliant beam (two halves, a revolute spring at the centre about
    # body x) and a payload centre of mass the controllers do not know.
    beam_stiffness_nm_per_rad: rigid   # rigid | the hinge's stiffness [N m/rad]
    beam_damping_nms_per_rad: 0.5      # the hinge's damping [N m s/rad]
    payload_com_offset_m: [0.0, 0.0, 0.0]   # the beam's centre of mass displaced, body frame [m]
  dynamics_model: paper            # paper (eq. state_space_equ) | rigid_body (R = Rz Ry Rx)
  integrator_substeps: 2           # RK4 steps per control period, integer 1..100
  gravity_mps2: 9.81               # g [m/s^2]
  quad_mass_kg: 1.4                # m_qi, each quadrotor [kg]
  payload_mass_kg: 0.45            # m_p, the beam [kg]
  payload_length_m: 2.2            # l_p, the beam lies along body y [m]
  arm_length_m: 0.225              # d, rotor arm [m]
  # rho_i: attachment point of UAV i relative to the system CoM, body frame [m] (ERRATA E7).
  # Its length is the number of quadrotors N (N >= 2); every per-UAV list below must match it.
  attachment_points_m: [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]
  # I_s = diag(I_sx, I_sy, I_sz) of the whole system [kg m^2], or "derived" to compute it from
  # the geometry (point-mass quadrotors plus quad_inertia_kgm2, plus a uniform thin beam).
  inertia_kgm2: [3.039, 0.051, 3.072]
  quad_inertia_kgm2: [0.02875, 0.0255, 0.04525]   # each quadrotor about its CoM [kg m^2]
  linear_drag_nspm: 0.0055         # k_dl [N s/m]
  angular_drag_nmsprad: 0.0055     # k_dr [N m s/rad] (ERRATA E11)
  rotor:                           # ERRATA E9
    thrust_coeff_n_per_radps2: 1.0e-5     # k_f: thrust k_f w^2 [N/(rad/s)^2]
    moment_coeff_nm_per_radps2: 1.6e-7    # k_m: drag moment k_m w^2 [N m/(rad/s)^2]
    speed_min_radps: 100           # w_min [rad/s], must be < speed_max_radps
    speed_max_radps: 1000          # w_max [rad/s]
  sensors:                         # one force-torque sensor per UAV attachment point
    force_bias_n: [[0.35, -0.20, 0.50], [-0.25, 0.15, -0.40]]    # constant bias, sensor frame [N]
    torque_bias_nm: [[0.02, -0.01, 0.00], [-0.01, 0.02, 0.01]]   # constant bias [N m]
    force_noise_std_n: 0.0         # white Gaussian noise per axis [N]
    torque_noise_std_nm: 0.0       # [N m]
    noise_seed: 1                  # unsigned integer
    mounting_yaw_deg: [0.0, 180.0] # sensor frame rotation about body z, per UAV [deg]
  # A person's live push (tandem/human_force_cmd: `tandem push`, Foxglove's Teleop panel),
  # applied in realtime on top of the scenario's forces, at the grip (docs/monitoring.md).
  live_push:
    enabled: true
    max_force_n: 20.0              # a larger command is applied at this magnitude [N]
    max_hold_s: 1.0                # a longer hold is cut to this [s]

# What the controllers believe about the vehicle (mass, inertia, drag, geometry, rotors).
# same_as_plant: a copy of the plant's vehicle keys (gravity_mps2 .. rotor) as given in this
# file, taken after the file and BEFORE any --set. Hence
#   --set plant.payload_mass_kg=0.9            changes the plant only (model mismatch), and
#   --set controller_model.payload_mass_kg=0.5 changes the model only.
# Alternatively a mapping with the vehicle keys of `plant` (no dynamics_model,
# integrator_substeps, sensors or live_push); keys it omits keep the plant's values. Its
# attachment_points_m must have the plant's N entries.
controller_model: same_as_plant

control:
  rate_hz: 1000                    # outer and inner loops [Hz], 10..20000
  position:                        # adaptive backstepping, eqs. virtual_cont_design_equ, adaptation_law
    kp: [18, 9, 18]                # K_p = diag(k_p1, k_p2, k_p3) > 0
    kv_initial: [2, 2, 2]          # K_v hat(0) > 0 (ERRATA E2, E3)
    beta: [0.4, 0.4, 0.4]          # B = diag(beta_1, beta_2, beta_3) > 0
    adaptation_enabled: true       # integrate K_v hat' = B E_v^2
    adaptation_law: robust         # robust: projection onto [kv_initial, kv_max], frozen while saturated or not in control; paper: the pure law (E3)
    kv_max: [3, 3, 3]              # null, or the projection bound on K_v hat, each >= kv_initial (E3)
    ep_sign: -1                    # -1: the paper's -E_p; +1: textbook backstepping (E2)
    compensation_natural_freq_radps: 1.0   # robust law: decay of the command-filter compensation, below the tilt's large-signal bandwidth [rad/s]
    min_vertical_accel_g: 0.2      # guard u_vz + g >= this x g, in (0, 1] [g] (E5)
    max_tilt_deg: 20               # clamp |phi_d|, |theta_d|, in (0, 90) [deg] (E5: 45; 20 stays below the watchdog's 25, docs/control.md "Saturation")
    yaw_des_deg: 0                 # psi_d, in [-180, 180] [deg]
  command_filter:                  # 2nd-order filter giving Phi_c and its derivatives (E13)
    natural_freq_radps: 60         # omega_n [rad/s]
    damping_ratio: 1.0             # 1: critically damped
    max_rate_radps: 1.0            # rate limit of the filtered command, every axis; 0: unlimited (the paper's) [rad/s]
    accel_authority_fraction: 0.5  # its acceleration limit: this share of each axis's moment authority at hover / inertia; 0: unlimited
  attitude:                        # FNTSMC, eqs. sliding_surface, control_final
    zeta: [22, 30, 22]             # zeta_phi, zeta_theta, zeta_psi > 0
    epsilon: 2                     # varepsilon >= 1
    gamma: 5                       # gamma > 0
    kappa1: 85                     # kappa_1 > 0
    kappa2: 55                     # kappa_2 > 0
    boundary_layer_radps: 0.5      # Phi_b of sat(S/Phi_b) [rad/s]; 0 gives the paper's sgn (E12)
    saturation_aware: true         # ask only for moments the allocation delivers at the commanded thrust; false: the paper's
  admittance:                      # M a + C v + K x = F_h (eq. equ4 as corrected by E14)
    virtual_mass_kg: [0.95, 0.95, 0.95]        # M [kg]
    virtual_damping_nspm: [1.54, 1.54, 1.54]   # C [N s/m]
    virtual_stiffness_npm: [0, 0, 0]           # K [N/m] (E11)
    force_threshold_n: 1.0                     # hard gate on |F| [N] (E15)
    force_lowpass_time_constant_s: 0.3         # unit-DC-gain low-pass [s] (E16)
  allocation:                      # weighted pseudo-inverse, eqs. cost_fun, h_matrix
    # sigma_ij: "default" for ERRATA E8's (1/4, 1/(2 d^2), 1/(2 d^2), 1/(4 c^2)) per UAV with
    # c = k_m/k_f, or a list of 4 N numbers > 0 (sigma_11 .. sigma_14, sigma_21 ..).
    sigma: default
    thrust_cap_fraction: 0.8       # cap U_th at this x N 4 k_f w_max^2, in (0, 1]
  bridge:                          # force-sensor bridge
    tare_duration_s: 0.1           # bias averaging window at start, on the ground [s]
    lowpass_time_constant_s: 0.0   # [s]; 0: no filtering in the bridge
  failsafe:                        # freshness and failsafe (docs/failsafe.md)
    stale_after_periods: 3         # an input this many control periods old is lost
    realtime_min_stale_ms: 50      # realtime: never declare a loss before this wall time [ms]
    handback_fresh_inputs: 10      # consecutive fresh inputs before control is handed back
    lockstep_input_timeout_ms: 200 # lockstep: wall time the admittance waits for a step's input; the position controller, the agents and the plant wait 2, 3, 4 times this (docs/failsafe.md, "Lockstep waits") [ms]
    emergency_hold_s: 2.0          # agents' local controller: hold position this long [s]
    emergency_descent_speed_mps: 0.4   # then descend at this speed, <= 0.5 [m/s]
    state_loss_hold_s: 0.5         # state lost: agents hold the last command this long [s]
    state_loss_ramp_s: 2.0         # then ramp the thrust down over this time [s]
    handback_blend_steps: 500      # bumpless hand-back: blend over this many steps
    flap_latch_s: 5.0              # an input lost again within this time of its hand-back stays lost (flapping link); 0: never [s]
    stop_time_constant_s: 0.62     # failsafes that bring the reference to rest stop at most this slowly (admittance M/C when shorter; 0.4 tripped the hand-back watchdog) [s]
    # Loss of control (agents): the paper mission and the pushes stay below 11.1 deg and
    # 0.80 rad/s; 20 ms of actuator delay trips the rate at about 0.6 s, before the oscillation
    # outgrows what the local controller recovers from (at 4 rad/s it no longer did).
    watchdog_max_tilt_deg: 25      # tilt above this lands [deg]
    watchdog_max_body_rate_radps: 2.0  # ... or a roll/pitch rate above this [rad/s]
  # Deployment settings, not control parameters: the services' runtime reads them
  # (tandem::config::Deployment); the control library and tandem-sim do not.
  standby:                         # hot standby: backup controllers, EXCLUSIVE ownership (docs/failsafe.md)
    enabled: false                 # EXCLUSIVE ownership on the standby topics; the same in every process
    liveliness_lease_ms: 20        # lease of the standby topics' writers: failover time [ms]
    participant_lease_ms: 150      # lease the standby topics' writers' participants announce: a Fast DDS reader's failover time; 0: the vendor's [ms]
    republish_ms: 10               # lockstep: a backup repeats its newest step this often while the chain stands still [ms]
    takeover_after_ms: 0           # lockstep: a backup takes over once the chain has stood still this long; 0: never (experimental, docs/failsafe.md) [ms]
    takeover_strength: 1000        # ... raising its writers' ownership strength to this (above every primary's)
