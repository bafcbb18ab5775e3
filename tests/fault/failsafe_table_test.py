"""The failsafe table, service by service, on real processes and both vendors (label fault).

Kills with restart run in lockstep paced at real time (`plant --pace 1`): the detection is exact
in steps, and the restart costs sim time as it would in flight. SIGSTOP, link delay and the
plant's loss need the wall clock, so they run in realtime at 1 kHz. docs/failsafe.md holds the
figures these tests print."""
import math
import os
import re
import unittest
from pathlib import Path

import yaml

import tandem_testlib as t

PUSH = """
name: failsafe-push
duration_s: {duration}
takeoff: {{altitude_m: 1.5, duration_s: 3.0}}
forces:
  - {{start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}}
"""
FAULT_T = 4.5
PERIOD_S = 0.001
# Paced lockstep: a missing input counts after 20 ms of wall time instead of 200 ms, so that a
# restart (about 0.5 s) is seen as the loss it is rather than as three slow steps.
FAST_TIMEOUT = ["--set", "control.failsafe.lockstep_input_timeout_ms=20"]


def compose_file(root: Path, restart=(), plant_args=()) -> Path:
    """deploy/compose.yaml with some services restarted on failure and extra plant options."""
    data = yaml.safe_load((t.SOURCE / "deploy" / "compose.yaml").read_text())
    for name in restart:
        data["services"][name]["restart"] = "on-failure"
    data["services"]["plant"]["command"] = list(data["services"]["plant"]["command"]) + list(plant_args)
    path = root / "compose.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def events_of(summary, service=None, to=None):
    return [e for e in summary["failsafe_events"]
            if (service is None or e["service"] == service) and (to is None or e["to"] == to)]


# Each case names the vendor it runs on; TANDEM_FAILSAFE_OTHER_VENDOR=1 runs every case on the
# other one (how docs/failsafe.md measures the table on both vendors).
OTHER_VENDOR = {"cyclonedds": "fastdds", "fastdds": "cyclonedds"}
SWAP_VENDORS = os.environ.get("TANDEM_FAILSAFE_OTHER_VENDOR") == "1"


class FailsafeCase(unittest.TestCase):
    def fly(self, vendor, *faults, mode="lockstep", duration=9.0, restart=(), pace=False, extra=()):
        vendor = OTHER_VENDOR[vendor] if SWAP_VENDORS else vendor
        self.vendor = vendor
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, PUSH.format(duration=duration))
            compose = compose_file(root, restart, ["--pace", "1"] if pace else [])
            args = ["--mode", mode, "--dds", vendor, "--compose", str(compose), *extra]
            for spec in faults:
                args += ["--fault", spec]
            res = t.tandem_run(scenario, root / "out", *args, timeout=600)
            self.assertEqual(res.returncode, 0, res.stdout[-3000:] + res.stderr[-3000:])
            summary = t.load_json(root / "out" / "summary.json")
            header, rows = t.read_csv(root / "out" / "trajectory.csv")
            logs = {p.stem: p.read_text(errors="replace") for p in (root / "out" / "logs").glob("*.log")}
        self.stdout = res.stdout
        self.assertIn("KIND", res.stdout, "no fault table at the end of the run")
        return summary, dict(zip(header, zip(*rows))), logs

    def assert_no_crash(self, summary):
        self.assertFalse(summary["crashed"], {k: summary[k] for k in ("crashed", "max_tilt_deg", "min_altitude_m")})
        self.assertFalse(summary["diverged"])

    def fired(self, summary, index=0):
        fired = summary["faults"][index]["fired_t_s"]
        self.assertIsNotNone(fired, summary["faults"])
        return fired

    def first_losses(self, summary, to_mode, since):
        """The first transition of each service into `to_mode` at or after `since`."""
        first = {}
        for e in events_of(summary, to=to_mode):
            if e["t_s"] >= since - PERIOD_S:
                first.setdefault(e["service"], e)
        return list(first.values())

    def assert_handed_back(self, summary, agents_lost_at):
        """After the agents flew their local controller, every agent blended back to normal
        without the loss-of-control watchdog tripping during the blend (which would latch it on
        its local controller: hold, descend, land)."""
        agents = ("agent-1", "agent-2")
        for name in agents:
            self.assertTrue([e for e in events_of(summary, name, "handback") if e["t_s"] > agents_lost_at],
                            f"{name} never started the hand-back: {summary['failsafe_events']}")
        tripped = [e for e in events_of(summary, to="emergency") if e["t_s"] > agents_lost_at
                   and e["from"] == "handback"]
        self.assertEqual(tripped, [], f"hand-back tripped the watchdog: {summary['failsafe_events']}")
        for name in agents:
            self.assertTrue([e for e in events_of(summary, name, "normal") if e["t_s"] > agents_lost_at],
                            f"{name} never handed back: {summary['failsafe_events']}")


class KillAndRestart(FailsafeCase):
    """SIGKILL during a push; the runner restarts the service (restart: on-failure).

    Every case must detect its loss within 3 periods, restore its state, hand back without
    tripping the agents' loss-of-control watchdog and be back under 5 cm within 2 s."""

    def restart_case(self, vendor, service, noticed_by, to_mode):
        summary, traj, _ = self.fly(vendor, f"kill:{service}@{FAULT_T}", restart=[service], pace=True,
                                    extra=FAST_TIMEOUT)
        fired = self.fired(summary)
        lost = self.first_losses(summary, to_mode, fired)
        self.assertEqual(sorted(e["service"] for e in lost), sorted(noticed_by), summary["failsafe_events"])
        for e in lost:
            self.assertIn("no sample for 3 periods", e["reason"])
            self.assertLessEqual(e["t_s"] - fired, 3 * PERIOD_S + 0.021)   # the sim clock file: every 20 steps
        self.assert_no_crash(summary)
        if to_mode == "emergency":
            self.assert_handed_back(summary, lost[0]["t_s"])
        else:
            for name in noticed_by:
                back = [e for e in events_of(summary, name, "normal") if e["t_s"] > lost[0]["t_s"]]
                self.assertTrue(back, f"{name} never handed back: {summary['failsafe_events']}")
            # The returning stage's reference follows the push again, from where the vehicle is:
            # no step that could trip the agents' watchdog.
            tripped = [e for e in events_of(summary, to="emergency") if e["t_s"] > lost[0]["t_s"]]
            self.assertEqual(tripped, [], f"hand-back tripped the watchdog: {summary['failsafe_events']}")
        self.assertIsNotNone(summary["recovered_s"], "never back under 5 cm with the chain in control")
        # The restart (about 0.25 s on both vendors) is part of the recovery time.
        self.assertLessEqual(summary["recovered_s"], 2.0)
        recovered = "-" if summary["recovered_s"] is None else f"{summary['recovered_s']:.2f} s"
        print(f"{self.vendor} kill+restart {service}: noticed at t={lost[0]['t_s']:.3f} s (kill {fired:.3f} s), "
              f"handed back, recovered after {recovered}, max error {summary['max_position_error_m'] * 100:.1f} cm")
        return summary, traj

    def test_position_ctrl_cyclonedds_and_kv_continuity(self):
        summary, traj = self.restart_case("cyclonedds", "position-ctrl", ["agent-1", "agent-2"], "emergency")
        # K_v hat resumes from the published state: the restarted controller's first value
        # continues the last one before the kill, far closer to it than to K_v hat(0) = 2
        # (a restart from K_v hat(0) would differ by all the adaptation so far).
        # (While no controller runs the record repeats the last setpoint's value.)
        fired = self.fired(summary)
        times, kv = traj["t_s"], traj["kv1"]
        last = max(i for i, t_s in enumerate(times) if t_s < fired)
        before = kv[last]
        resumed = next(v for v in kv[last + 1:] if v != before)
        print(f"kv1 before the kill {before:.6f}, first value of the restarted controller {resumed:.6f}")
        adapted = abs(before - 2.0)
        self.assertGreater(adapted, 0.005, "K_v hat had not adapted: the check would prove nothing")
        self.assertLess(abs(resumed - before), 0.1 * adapted, "K_v hat did not resume from the published state")
        for axis in ("kv2", "kv3"):
            values = traj[axis]
            self.assertLess(max(abs(b - a) for a, b in zip(values, values[1:])), 1e-3, axis)

    def test_attitude_ctrl_fastdds(self):
        self.restart_case("fastdds", "attitude-ctrl", ["agent-1", "agent-2"], "emergency")

    def test_allocator_cyclonedds(self):
        self.restart_case("cyclonedds", "allocator", ["agent-1", "agent-2"], "emergency")

    def test_admittance_fastdds(self):
        self.restart_case("fastdds", "admittance", ["position-ctrl"], "follow-person")

    def test_force_bridge_cyclonedds(self):
        summary, _ = self.restart_case("cyclonedds", "force-bridge", ["admittance"], "read-sensors")

    def test_agent_cyclonedds(self):
        summary, traj, _ = self.fly("cyclonedds", f"kill:agent-1@{FAULT_T}", restart=["agent-1"], pace=True,
                                    extra=FAST_TIMEOUT)
        fired = self.fired(summary)
        held = events_of(summary, "plant", "hold-command")
        self.assertTrue(held, summary["failsafe_events"])
        self.assertGreaterEqual(held[0]["t_s"], fired - PERIOD_S)
        self.assertLessEqual(held[0]["t_s"], fired + 3 * PERIOD_S + 0.02)   # clock file: every 20 steps
        self.assertTrue([e for e in events_of(summary, "plant", "normal") if e["t_s"] > held[0]["t_s"]])
        self.assert_no_crash(summary)
        self.assertIsNotNone(summary["recovered_s"])
        self.assertLessEqual(summary["recovered_s"], 2.0)
        print(f"{self.vendor} kill+restart agent-1: plant holds at t={held[0]['t_s']:.3f} s, recovered after "
              f"{summary['recovered_s']:.2f} s")


class KillWithoutRestart(FailsafeCase):
    """The upstream stages' failsafes hold the vehicle where it is (lockstep, exact)."""

    def test_force_bridge_lost_means_the_admittance_reads_the_sensors(self):
        summary, traj, _ = self.fly("fastdds", f"kill:force-bridge@{FAULT_T}")
        fired = self.fired(summary)
        lost = events_of(summary, "admittance", "read-sensors")
        self.assertEqual(len(lost), 1, summary["failsafe_events"])
        self.assertIn("no sample for 3 periods", lost[0]["reason"])
        self.assertLess(lost[0]["t_s"] - fired, 0.02 + 3 * PERIOD_S)
        self.assert_no_crash(summary)
        # The admittance estimates the wrench from the sensors itself (the bridge's estimator,
        # with the bridge's tare): the same wrench, step by step, so the flight is the
        # fault-free one, bit for bit (a zero-force failsafe would have stopped the reference
        # at about half of the push's 5.19 m).
        with t.tempdir() as tmp:
            scenario = t.write_scenario(Path(tmp), PUSH.format(duration=9.0))
            sim = t.tandem_sim(scenario, Path(tmp) / "sim")
            self.assertEqual(sim.returncode, 0, sim.stderr)
            fault_free = t.read_csv(Path(tmp) / "sim" / "trajectory.csv")
        self.assertEqual(traj["x_ref_m"], dict(zip(fault_free[0], zip(*fault_free[1])))["x_ref_m"])
        self.assertLess(abs(traj["x_ref_m"][-1] - 4.0 * 2.0 / 1.54), 0.1)

    def test_admittance_lost_means_the_position_controller_follows_the_person(self):
        summary, traj, _ = self.fly("cyclonedds", f"kill:admittance@{FAULT_T}")
        fired = self.fired(summary)
        lost = events_of(summary, "position-ctrl", "follow-person")
        self.assertEqual(len(lost), 1, summary["failsafe_events"])
        self.assertLess(lost[0]["t_s"] - fired, 0.02 + 3 * PERIOD_S)
        self.assert_no_crash(summary)
        # The controller's reference goes on with the admittance's model and the person's
        # wrench (the plant's record keeps the last reference it received, so the recorded
        # error is not the controller's): the vehicle follows the rest of the push (5.19 m in
        # all, as without the fault) and comes to rest; it holds the height, and once nobody
        # pushes it descends at the bounded speed (the admittance, which generates the
        # landing, is gone).
        self.assertLess(abs(summary["final_position_m"][0] - 4.0 * 2.0 / 1.54), 0.15, summary["final_position_m"])
        # Coming to rest with the admittance's time constants (M/C 0.62 s, the force's
        # low-pass 0.3 s) from the push's end at 6 s.
        self.assertLess(max(abs(v) for v in traj["vx_mps"][-50:]), 0.1)
        descent = [v for tt, v in zip(traj["t_s"], traj["vz_mps"]) if tt > lost[0]["t_s"] + 2.0]
        self.assertLess(min(descent), -0.2, "the reference did not descend after the hold")
        self.assertGreaterEqual(min(descent), -0.5 - 0.05)
        self.assertLess(summary["max_tilt_deg"], 15.0)


class StopAndContinue(FailsafeCase):
    """SIGSTOP of a controller for 200 ms during a push (realtime 1 kHz): noticed, handed back
    after SIGCONT without tripping the loss-of-control watchdog, no crash."""

    def stop_case(self, vendor, service):
        summary, _, _ = self.fly(vendor, f"stop:{service}@{FAULT_T}+0.2", mode="realtime")
        fired = self.fired(summary)
        lost = self.first_losses(summary, "emergency", fired - 0.01)
        self.assertEqual(sorted(e["service"] for e in lost), ["agent-1", "agent-2"], summary["failsafe_events"])
        for e in lost:
            self.assertRegex(e["reason"], r"no sample for \d+ periods")
            self.assertLess(e["t_s"] - fired, 0.2, "noticed only after the stop ended")
        self.assert_no_crash(summary)
        self.assert_handed_back(summary, lost[0]["t_s"])
        print(f"{self.vendor} stop {service} 200 ms: noticed after {(lost[0]['t_s'] - fired) * 1000:.0f} ms, "
              f"handed back, recovered after {summary['recovered_s']} s")

    def test_position_ctrl_cyclonedds(self):
        self.stop_case("cyclonedds", "position-ctrl")

    def test_attitude_ctrl_fastdds(self):
        self.stop_case("fastdds", "attitude-ctrl")

    def test_allocator_cyclonedds(self):
        self.stop_case("cyclonedds", "allocator")


class ActuatorDelay(FailsafeCase):
    """Delay on the actuator path (tandem/allocation, into the agents), realtime 1 kHz
    (ERRATA "Delay tolerance": clean to about 5 ms, diverging beyond about 16 ms)."""

    def test_5_ms_keeps_the_error_under_5_cm(self):
        # One flight. The bound is the tracking criterion of every push case, 5 cm (the
        # fault-free push's largest error is 3.3 cm, docs/failsafe.md): 5 ms on the actuator
        # path must not take the vehicle past it. Realtime: missed deadlines add to the 5 ms (docs/failsafe.md, "Known
        # limits"), so they are in the message.
        summary, _, _ = self.fly("cyclonedds", "delay:tandem/allocation@3.5=5", mode="realtime")
        timing = summary.get("timing") or {}
        load = (f"{timing.get('deadline_misses')} missed deadlines, "
                f"{timing.get('overruns')} overruns in {timing.get('steps')} steps")
        self.assertEqual(summary["failsafe_events"], [], load)
        self.assertLess(summary["max_position_error_m"], 0.05, load)
        self.assert_no_crash(summary)
        print(f"{self.vendor} delay 5 ms: max error {summary['max_position_error_m'] * 100:.2f} cm ({load})")

    def test_20_ms_is_detected_and_the_agents_land(self):
        # 14 s: the local controller follows the push (until 6 s) and descends once it has
        # come to rest, from 1.5 m at 0.4 m/s.
        summary, _, logs = self.fly("cyclonedds", "delay:tandem/allocation@3.5=20", mode="realtime",
                                    duration=14.0, extra=["--set", "control.failsafe.emergency_hold_s=0.5"])
        lost = events_of(summary, to="emergency")
        self.assertEqual(sorted(e["service"] for e in lost), ["agent-1", "agent-2"], summary["failsafe_events"])
        for e in lost:
            self.assertIn("loss of control", e["reason"])
        self.assertEqual(events_of(summary, to="handback"), [], "handed back to a chain that cannot fly")
        self.assert_no_crash(summary)
        self.assertIsNotNone(summary["touchdown_speed_mps"], "did not land")
        self.assertLess(summary["touchdown_speed_mps"], 0.5)
        print(f"{self.vendor} delay 20 ms: {lost[0]['reason']} at t={lost[0]['t_s']:.3f} s; touchdown "
              f"{summary['touchdown_speed_mps']:.2f} m/s, max tilt {summary['max_tilt_deg']:.1f} deg")


class PlantLoss(FailsafeCase):
    def test_agents_hold_then_ramp_down_and_resume(self):
        # SIGSTOP, not SIGKILL: the plant is the simulated world (its summary is the record).
        summary, traj, logs = self.fly("fastdds", f"stop:plant@{FAULT_T}+3.5", mode="realtime")
        fired = self.fired(summary)
        stalls = summary["timing"]["stalls"]
        # The stop is the plant's stall of its length: it resumes 3.5 s behind.
        self.assertTrue([st for st in stalls if st["behind_ms"] > 3000 and st["t_s"] >= fired], stalls)
        # The stop's loss: the agents noticed it within the state's stale time (sim time stands
        # still while the plant is stopped, so its step is the stop's).
        in_stop = lambda e: fired - PERIOD_S <= e["t_s"] <= fired + 0.2
        for name in ("agent-1", "agent-2"):
            lost = [e for e in events_of(summary, name, "state-lost") if in_stop(e)]
            self.assertEqual(len(lost), 1, summary["failsafe_events"])
            ms = int(re.search(r"no plant state for (\d+) ms", lost[0]["reason"]).group(1))
            self.assertGreaterEqual(ms, 50)
            self.assertLess(ms, 200)
            self.assertTrue([e for e in events_of(summary, name, "normal") if e["t_s"] > lost[0]["t_s"]],
                            "the agent never resumed")
            self.assertIn("rotors stopped", logs[name])
        # What the world applies after it resumes is not asserted: the commands sent while the
        # plant was stopped queue in its socket buffer, which overflows in 3.5 s, and the agents
        # answer the first fresh states at once. The agents' side is in their logs above.
        self.assert_no_crash(summary)
        # Gaps of the state's delivery outside the stop (a 50 ms one, now and then, on the 2-core
        # machine, with no stall of the plant's own: docs/failsafe.md, "Known limits") are
        # printed, not asserted here: distributed_realtime_test flies without any fault.
        others = [(e["service"], e["t_s"], e["reason"]) for e in events_of(summary, to="state-lost") if not in_stop(e)]
        print(f"{self.vendor} plant stopped 3.5 s: noticed {[e['reason'] for e in events_of(summary, to='state-lost') if in_stop(e)]}; "
              f"other state gaps: {others}; the plant's stalls: {stalls}")


class CorruptEveryTopic(FailsafeCase):
    """NaN, Inf and absurd values on every topic: rejected and counted where they arrive; none
    reaches a rotor command."""

    TOPICS = {"tandem/ft_raw": ["force-bridge"], "tandem/state": ["force-bridge", "admittance", "position-ctrl",
                                                                  "attitude-ctrl", "agent-1", "agent-2"],
              "tandem/human_wrench": ["admittance"], "tandem/reference": ["position-ctrl", "plant"],
              "tandem/setpoint": ["attitude-ctrl", "plant"], "tandem/wrench_cmd": ["allocator", "plant"],
              "tandem/allocation": ["agent-1", "agent-2"], "tandem/rotor_cmd": ["plant"]}
    # Not here: tandem/heartbeat has no floating-point field to corrupt, tandem/status is sent
    # only on a transition (nothing may be in flight in a window), and the *_state topics are
    # read once at a start.

    def corrupt_case(self, vendor):
        # Three steps each (fewer than the 3 stale periods would be; three periods make a
        # failsafe likely on the state), one topic after the other.
        faults = [f"corrupt:{topic}@{4.2 + 0.3 * i:.1f}+0.003" for i, topic in enumerate(self.TOPICS)]
        summary, traj, logs = self.fly(vendor, *faults)
        rejected = summary["samples_rejected"]
        for topic, consumers in self.TOPICS.items():
            for service in consumers:
                self.assertIn(topic, logs[service], f"{service} logged no rejection on {topic}")
            self.assertTrue(any(rejected.get(s, 0) > 0 for s in consumers), (topic, rejected))
        for column, values in traj.items():
            self.assertTrue(all(math.isfinite(v) for v in values), f"non-finite value in {column}")
        for column in [c for c in traj if c.startswith("w_")]:
            self.assertLess(max(traj[column]), 1e4)
        self.assert_no_crash(summary)
        print(f"{self.vendor} corrupt on every topic: rejected {rejected}")

    def test_fastdds(self):
        self.corrupt_case("fastdds")


if __name__ == "__main__":
    t.main()
