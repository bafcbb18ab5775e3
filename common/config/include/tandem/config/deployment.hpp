// The deployment's settings: how the processes of a system find, wait for and replace each
// other, not what the control law computes. They live in the same YAML file and under the
// same keys as the control parameters (control.standby.*, control.failsafe.
// lockstep_input_timeout_ms; config/default.yaml), but not in tandem::control::Params: the
// pure control library never sees them; the service runtime does
// (runtime::ServiceContext::deployment()), and tandem-sim passes the lockstep wait to its
// delay model (chain::SimulationOptions).
#pragma once

namespace tandem::config {

/// Hot standby (docs/failsafe.md, "Hot standby"): a backup position controller, attitude
/// controller or allocator publishes the same topics as its primary with EXCLUSIVE ownership.
struct StandbyParams {
  /// EXCLUSIVE ownership on the standby topics. DDS matches only endpoints that agree, so every
  /// process of a system must have the same value (deploy/compose.standby.yaml sets it for all).
  bool enabled = false;
  /// Liveliness lease of every writer of a standby topic: a consumer's reader switches to the
  /// backup this long after the primary's last liveliness assertion. Shorter than the
  /// consumers' stale threshold (3 periods, lockstep_input_timeout_ms), so that no failsafe fires.
  double liveliness_lease_ms = 20.0;
  /// The lease the participant of every standby-topic writer (primaries and backups)
  /// announces (its SPDP lease): a Fast
  /// DDS 2.9 reader keeps a killed EXCLUSIVE owner until the owner's participant lease runs
  /// out (20 s on Fast DDS, 10 s on Cyclone DDS by default), whatever the writer's liveliness
  /// lease; with this lease it gives it up in time. Below the consumers' stale threshold in
  /// lockstep (the consumers' waits, 2 to 4 x lockstep_input_timeout_ms); 0: the vendor profile's.
  double participant_lease_ms = 150.0;
  /// Lockstep: while the chain stands still after its newest step, a backup publishes that
  /// step's output again this often, so that a consumer whose reader just switched to it gets
  /// the step (the first copy was dropped by ownership while the primary was alive).
  double republish_ms = 10.0;
  /// Lockstep: a backup that has seen the chain stand still this long after its newest step
  /// takes over: it raises its writers' ownership strength to takeover_strength, above every
  /// primary's. A Cyclone DDS reader gives up a killed owner after its lease; a Fast DDS 2.9
  /// reader keeps it until the owner's participant lease runs out (10-20 s), but follows a
  /// strength change at once.
  double takeover_after_ms = 0.0;   // 0: never (experimental)
  int takeover_strength = 1000;
};

struct Deployment {
  StandbyParams standby{};
  /// Lockstep: the wall time the first waiting consumer (the admittance) waits for a step's
  /// input; each later one waits one more (chain::LockstepWaiter, docs/failsafe.md "Lockstep
  /// waits"). YAML: control.failsafe.lockstep_input_timeout_ms.
  double lockstep_input_timeout_ms = 200.0;
};

}  // namespace tandem::config
