"""Realtime at 1 kHz for 20 s with a push, on each vendor: the final position is within 2 cm
of the impulse over the virtual damping, and the timing statistics are reported."""
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: realtime-push
duration_s: 20.0
takeoff: {altitude_m: 1.5, duration_s: 4.0}
forces:
  - {start_s: 6.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
"""
DAMPING_NSPM = 1.54


class RealtimeOneKilohertz(unittest.TestCase):
    def fly(self, vendor: str):
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, SCENARIO)
            res = t.tandem_run(scenario, root / "out", "--mode", "realtime", "--dds", vendor)
            self.assertEqual(res.returncode, 0, f"{res.stdout}\n{res.stderr}")
            summary = t.load_json(root / "out" / "summary.json")
        impulse = summary["force_impulse_ns"][0]
        self.assertGreater(impulse, 7.5, "the push did not reach the admittance")
        self.assertAlmostEqual(summary["final_position_m"][0], impulse / DAMPING_NSPM, delta=0.02)
        self.assertAlmostEqual(summary["final_position_m"][2], 1.5, delta=0.02)
        # A healthy realtime run must not trip a failsafe.
        self.assertEqual(summary.get("failsafe_events"), [], summary.get("failsafe_events"))
        timing = summary["timing"]
        lat = timing["state_to_rotor_cmd_latency_us"]
        for key in ("p50", "p99", "max"):
            self.assertGreater(lat[key], 0.0)
        self.assertLessEqual(lat["p50"], lat["p99"])
        self.assertGreater(lat["samples"], 15000, "most steps should have a complete set of rotor commands")
        for key in ("deadline_misses", "late_commands", "missing_commands"):
            self.assertIn(key, timing)
        print(f"{vendor}: latency p50 {lat['p50']:.0f} us p99 {lat['p99']:.0f} us max {lat['max']:.0f} us, "
              f"deadline misses {timing['deadline_misses']}")

    def test_fastdds(self):
        self.fly("fastdds")

    def test_cyclonedds(self):
        self.fly("cyclonedds")


if __name__ == "__main__":
    t.main()
