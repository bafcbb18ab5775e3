# Tandem with hot standby: the default system (compose.yaml, kept identical here: a test
# checks it) plus a backup of the position controller, the attitude controller and the
# allocator. Each backup runs the same stage on the same inputs and publishes the same topics
# with a lower EXCLUSIVE ownership strength; when its primary dies the consumers switch to it
# with no failsafe (docs/failsafe.md, "Hot standby"). Every process gets
# control.standby.enabled=true (EXCLUSIVE ownership: DDS matches only endpoints that agree).
# Any process may run on either vendor: the primaries and backups announce a short
# participant lease (control.standby.participant_lease_ms), which is when a Fast DDS 2.9
# reader leaves a dead owner. Use it with
# `tandem run --compose deploy/compose.standby.yaml ...`; a vendor per service with
# `--dds-of attitude-ctrl-backup=fastdds` as for any service.
#
# Used three ways: `tandem run` / `tandem up` start these commands as local processes
# (honouring command, environment, depends_on, restart and x-tandem; see docs/runner.md),
# and podman-compose / docker compose run the same file with containers of
# localhost/tandem:latest. The variables below are set by the runner from its options;
# for a container run, export them (TANDEM_SCENARIO is required).
name: tandem

# Topics per service for `tandem keystore` (as in compose.yaml; docs/security.md).
x-tandem:
  every-service: {publishes: [tandem/heartbeat, tandem/status]}

# Shared settings, merged into each service with `<<: *service` (plain YAML merge keys).
x-service: &service
  image: localhost/tandem:latest
  pull_policy: never  # no registry: the image is built locally
  init: true          # so that `down` does not wait for the stop timeout
  restart: "no"
  # Real-time scheduling (config/scheduling.yaml, docs/realtime.md): SCHED_FIFO and locked
  # memory inside the container. The capabilities make rtprio and memlock limits needless
  # (and `ulimits` made runc refuse to start the containers here). A kernel with real-time
  # group scheduling also needs a real-time budget for the container's cgroup (podman
  # --cpu-rt-runtime; podman-compose 1.0.3 has no key for it): without one, each service
  # warns once and runs with the normal scheduler.
  cap_add: [SYS_NICE, IPC_LOCK]
  environment:
    TANDEM_DDS: "${TANDEM_DDS:-cyclonedds}"
    TANDEM_DOMAIN_ID: "${TANDEM_DOMAIN_ID:-0}"
  networks: [tandem]

services:
  force-bridge:
    <<: *service
    command: ["tandem-force-bridge", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: bridge
      publishes: [tandem/human_wrench, tandem/bridge_state]
      subscribes: [tandem/ft_raw, tandem/state, tandem/bridge_state]

  admittance:
    <<: *service
    command: ["tandem-admittance", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}",
              "--scenario", "${TANDEM_SCENARIO:?set TANDEM_SCENARIO to a scenario file}"]
    x-tandem:
      role: controller
      publishes: [tandem/reference]
      subscribes: [tandem/human_wrench, tandem/state, tandem/admittance_state, tandem/ft_raw, tandem/bridge_state]

  position-ctrl:
    <<: *service
    command: ["tandem-position-ctrl", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: controller
      publishes: [tandem/setpoint, tandem/position_ctrl_state]
      subscribes: [tandem/reference, tandem/state, tandem/position_ctrl_state, tandem/human_wrench]

  attitude-ctrl:
    <<: *service
    command: ["tandem-attitude-ctrl", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: controller
      publishes: [tandem/wrench_cmd]
      subscribes: [tandem/setpoint, tandem/state]

  allocator:
    <<: *service
    command: ["tandem-allocator", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem: {role: allocator, publishes: [tandem/allocation/uav1, tandem/allocation/uav2], subscribes: [tandem/wrench_cmd]}

  agent-1:
    <<: *service
    command: ["tandem-actuator-agent", "--set", "control.standby.enabled=true", "--uav", "1",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: agent
      uav: 1
      publishes: [tandem/rotor_cmd]
      subscribes: [tandem/allocation/uav1, tandem/state, tandem/human_wrench]

  agent-2:
    <<: *service
    command: ["tandem-actuator-agent", "--set", "control.standby.enabled=true", "--uav", "2",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: agent
      uav: 2
      publishes: [tandem/rotor_cmd]
      subscribes: [tandem/allocation/uav2, tandem/state, tandem/human_wrench]

  # Hot standby: the backups. They take the primaries' inputs and publish the same topics.
  position-ctrl-backup:
    <<: *service
    command: ["tandem-position-ctrl", "--role", "backup", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: controller
      publishes: [tandem/setpoint, tandem/position_ctrl_state]
      subscribes: [tandem/reference, tandem/state, tandem/position_ctrl_state, tandem/human_wrench]
      standby_of: position-ctrl

  attitude-ctrl-backup:
    <<: *service
    command: ["tandem-attitude-ctrl", "--role", "backup", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: controller
      publishes: [tandem/wrench_cmd]
      subscribes: [tandem/setpoint, tandem/state]
      standby_of: attitude-ctrl

  allocator-backup:
    <<: *service
    command: ["tandem-allocator", "--role", "backup", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: allocator
      # One topic per UAV: each agent is granted only its own slice.
      publishes: [tandem/allocation/uav1, tandem/allocation/uav2]
      subscribes: [tandem/wrench_cmd]
      standby_of: allocator

  # The plant starts last and begins the lockstep once every other service is ready; a run
  # ends when it exits with code 0 after writing trajectory.csv and summary.json to --out.
  plant:
    <<: *service
    command: ["tandem-plant", "--set", "control.standby.enabled=true",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}",
              "--scenario", "${TANDEM_SCENARIO:?set TANDEM_SCENARIO to a scenario file}",
              "--out", "${TANDEM_OUT:-/out}",
              # it waits for the backups too, so that they follow the chain from step 0
              "--expect", "force-bridge,admittance,position-ctrl,attitude-ctrl,allocator,agent-1,agent-2,position-ctrl-backup,attitude-ctrl-backup,allocator-backup"]
    depends_on: [force-bridge, admittance, position-ctrl, attitude-ctrl, allocator,
                 agent-1, agent-2, position-ctrl-backup, attitude-ctrl-backup, allocator-backup]
    x-tandem:
      role: plant
      publishes: [tandem/state, tandem/ft_raw, tandem/position_ctrl_state, tandem/admittance_state, tandem/bridge_state]
      subscribes: [tandem/rotor_cmd, tandem/reference, tandem/setpoint, tandem/wrench_cmd, tandem/status, tandem/heartbeat, tandem/position_ctrl_state, tandem/admittance_state, tandem/bridge_state]

networks:
  tandem:
    internal: true  # nothing routes off the machine; multicast stays on the bridge
