# How each service process is scheduled: real-time policy and priority, locked memory, CPUs.
# docs/realtime.md explains the choices. This file is built into every service; a file given
# with --sched-config FILE (or $TANDEM_SCHED_CONFIG) overlays it key by key, like a parameter
# file overlays config/default.yaml, and --sched-policy / --sched-priority / --cpus win over both.

# fifo: SCHED_FIFO at each service's priority, where the system allows it (CAP_SYS_NICE, or an
# rtprio limit >= the priority); where it does not, one warning line and the normal scheduler.
# other: the normal scheduler (SCHED_OTHER) for every service.
policy: fifo

# mlockall(MCL_CURRENT | MCL_FUTURE) before the participant exists, where allowed (CAP_IPC_LOCK or
# an unlimited memlock limit; else one warning line): no page of a service is paged out or
# faulted in on the step path.
lock_memory: true
# Heap touched once and kept before the first step (malloc never gives it back to the kernel
# and serves every thread from it) [MiB].
prefault_heap_mib: 16
# The stack of every thread created after (the DDS threads); locked memory is faulted in whole,
# so it is kept small [KiB].
thread_stack_kib: 2048

# Per service kind: the SCHED_FIFO priority, 1..98 (0: not real-time), and the CPUs it may run
# on ([]: any). One priority for the whole chain, the plant (the clock) included: one sample is
# in flight at a time, and a stage that preempted the one before it would only interrupt that
# stage's send to its other readers and its middleware's acknowledgements (measured worse on
# both vendors, docs/realtime.md). At 50 every stage preempts everything that is not the
# chain, and stays below the kernel's own real-time threads (99). The recorder is outside the
# loop and must never delay it in realtime; in lockstep, where no deadline is kept and the
# chain takes every core, a recorder below the chain fell seconds behind and lost what ran out
# of the writers' history (a third of a 9 s flight), so it runs with the chain there
# ("<kind>-lockstep": the entry a service of that kind takes in lockstep). No CPU pinning: on
# 2 cores it was measured worse too.
services:
  plant:         {priority: 50, cpus: []}
  agent:         {priority: 50, cpus: []}
  allocator:     {priority: 50, cpus: []}
  attitude-ctrl: {priority: 50, cpus: []}
  position-ctrl: {priority: 50, cpus: []}
  admittance:    {priority: 50, cpus: []}
  force-bridge:  {priority: 50, cpus: []}
  recorder:      {priority: 0, cpus: []}
  recorder-lockstep: {priority: 50, cpus: []}
  # tandem monitor (and its Foxglove bridge), an observer like the recorder: below the chain in
  # realtime; with it in lockstep (`tandem monitor --mode lockstep`), where below it the
  # monitor's readers received next to nothing.
  monitor:       {priority: 0, cpus: []}
  monitor-lockstep: {priority: 50, cpus: []}
