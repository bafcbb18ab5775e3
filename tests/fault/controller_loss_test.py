"""SIGKILL of a controller during a push, without restart, on both vendors (lockstep): every
agent notices the stale allocation within 3 control periods, switches to its local emergency
controller, and the system lands softly instead of falling."""
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: controller-loss
duration_s: 14.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
"""


class ControllerLoss(unittest.TestCase):
    def fly(self, vendor: str, service: str):
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, SCENARIO)
            res = t.tandem_run(scenario, root / "out", "--mode", "lockstep", "--dds", vendor,
                               "--fault", f"kill:{service}@5", timeout=600)
            self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
            summary = t.load_json(root / "out" / "summary.json")
        fired = summary["faults"][0]["fired_t_s"]
        self.assertIsNotNone(fired, "the kill never fired")
        events = [e for e in summary["failsafe_events"] if e["to"] == "emergency"]
        self.assertEqual(sorted(e["service"] for e in events), ["agent-1", "agent-2"], summary["failsafe_events"])
        for e in events:
            self.assertIn("no sample for 3 periods", e["reason"])
            self.assertGreaterEqual(e["t_s"], fired)
        # Both agents switch within one step of each other: a kill of the allocator can fall
        # between its two per-UAV samples of a step, so one agent saw one more allocation.
        self.assertLessEqual(abs(events[0]["t_s"] - events[1]["t_s"]), 0.001 + 1e-9)
        self.assertFalse(summary["crashed"], summary)
        self.assertIsNotNone(summary["touchdown_speed_mps"], "never landed")
        self.assertLess(summary["touchdown_speed_mps"], 0.5)
        self.assertLessEqual(summary["max_descent_speed_mps"], 0.5)
        self.assertAlmostEqual(summary["final_position_m"][2], 0.0, delta=1e-6)
        print(f"{vendor} {service}: emergency at t={events[0]['t_s']:.3f} s (kill at {fired:.3f} s), "
              f"touchdown {summary['touchdown_speed_mps']:.2f} m/s")

    def test_position_ctrl_fastdds(self):
        self.fly("fastdds", "position-ctrl")

    def test_attitude_ctrl_cyclonedds(self):
        self.fly("cyclonedds", "attitude-ctrl")

    def test_allocator_cyclonedds(self):
        self.fly("cyclonedds", "allocator")

    def test_allocator_fastdds(self):
        self.fly("fastdds", "allocator")


if __name__ == "__main__":
    t.main()
