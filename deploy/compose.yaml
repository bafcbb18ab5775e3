# Tandem as a compose project: one service per process of the control chain.
#
# Used three ways: `tandem run` / `tandem up` start these commands as local processes
# (honouring command, environment, depends_on, restart and x-tandem; see docs/runner.md),
# and podman-compose / docker compose run the same file with containers of
# localhost/tandem:latest (built by `tandem deploy image`; docs/deployment.md). The variables
# below are set by the runner from its options; for a container run, export them
# (TANDEM_SCENARIO is required, a path inside the image such as
# /opt/tandem/scenarios/paper-mission.yaml) and CONTAINERS_CONF=deploy/containers.conf.
# In the image the services use the lan profile on eth0 of the internal network below.
name: tandem

# Topics: each service's x-tandem block lists the topics it publishes and subscribes to,
# and every-service those that every service uses (runtime/service.cpp). `tandem keystore`
# turns them into the DDS Security permissions of each service, granting exactly these
# (docs/security.md): a new service needs its block, then `tandem keystore add-service`.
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
  # Containers: one host directory at /out for every service (the plant writes the flight
  # record there; a parameter overlay placed there can be named by TANDEM_PARAMS=/out/...).
  volumes: ["${TANDEM_HOST_OUT:-./out}:/out"]

services:
  force-bridge:
    <<: *service
    command: ["tandem-force-bridge",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: bridge
      publishes: [tandem/human_wrench, tandem/bridge_state]
      subscribes: [tandem/ft_raw, tandem/state, tandem/bridge_state]

  admittance:
    <<: *service
    command: ["tandem-admittance",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}",
              "--scenario", "${TANDEM_SCENARIO:?set TANDEM_SCENARIO to a scenario file}"]
    x-tandem:
      role: controller
      publishes: [tandem/reference]
      subscribes: [tandem/human_wrench, tandem/state, tandem/admittance_state, tandem/ft_raw, tandem/bridge_state]

  position-ctrl:
    <<: *service
    command: ["tandem-position-ctrl",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: controller
      publishes: [tandem/setpoint, tandem/position_ctrl_state]
      subscribes: [tandem/reference, tandem/state, tandem/position_ctrl_state, tandem/human_wrench]

  attitude-ctrl:
    <<: *service
    command: ["tandem-attitude-ctrl",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: controller
      publishes: [tandem/wrench_cmd]
      subscribes: [tandem/setpoint, tandem/state]

  allocator:
    <<: *service
    command: ["tandem-allocator",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: allocator
      # One topic per UAV: each agent is granted only its own slice.
      publishes: [tandem/allocation/uav1, tandem/allocation/uav2]
      subscribes: [tandem/wrench_cmd]

  agent-1:
    <<: *service
    command: ["tandem-actuator-agent", "--uav", "1",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: agent
      uav: 1
      publishes: [tandem/rotor_cmd]
      subscribes: [tandem/allocation/uav1, tandem/state, tandem/human_wrench]

  agent-2:
    <<: *service
    command: ["tandem-actuator-agent", "--uav", "2",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}"]
    x-tandem:
      role: agent
      uav: 2
      publishes: [tandem/rotor_cmd]
      subscribes: [tandem/allocation/uav2, tandem/state, tandem/human_wrench]

  # The plant starts last and begins the lockstep once every other service is ready; a run
  # ends when it exits with code 0 after writing trajectory.csv and summary.json to --out.
  plant:
    <<: *service
    command: ["tandem-plant",
              "--params", "${TANDEM_PARAMS:-/opt/tandem/config/default.yaml}",
              "--mode", "${TANDEM_MODE:-lockstep}",
              "--scenario", "${TANDEM_SCENARIO:?set TANDEM_SCENARIO to a scenario file}",
              "--out", "${TANDEM_OUT:-/out}"]
    depends_on: [force-bridge, admittance, position-ctrl, attitude-ctrl, allocator,
                 agent-1, agent-2]
    x-tandem:
      role: plant
      # The plant also keeps the services' state topics for their restarted successors.
      publishes: [tandem/state, tandem/ft_raw, tandem/position_ctrl_state, tandem/admittance_state,
                  tandem/bridge_state]
      subscribes: [tandem/rotor_cmd, tandem/reference, tandem/setpoint, tandem/wrench_cmd,
                   tandem/status, tandem/heartbeat, tandem/position_ctrl_state,
                   tandem/admittance_state, tandem/bridge_state]

networks:
  tandem:
    internal: true  # nothing routes off the machine; multicast stays on the bridge
