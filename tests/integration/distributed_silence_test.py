"""A chain stage silenced from step k in distributed lockstep equals `tandem-sim --fault` bit for
bit (docs/failsafe.md, "Lockstep waits"): the topic's every sample is dropped from 4.5 s, in
mid-push, to the end of the flight; the stage after it detects the loss and flies its
failsafe, and the stages downstream wait for that failsafe's output instead of giving up at
the same moment. Compared: the trajectory's bytes, and the failsafe events (one format for
both: service, step, input, from, to, reason). On each vendor and mixed; each process maps
its vendor's library only."""
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: test-silence
duration_s: 8.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 1.0, force_n: [3.0, 0.0, 0.0]}
"""
# Silenced from 4.5 s to beyond the end of the flight.
SILENCE = "drop:{topic}@4.5+100=1"
MIXED = {"force-bridge": "fastdds", "position-ctrl": "fastdds", "allocator": "fastdds", "agent-2": "fastdds"}


class SilencedStageEqualsSimulator(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = t.write_scenario(cls.root, SCENARIO)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def silence(self, topic: str, expected_failsafe: tuple[str, str], vendor_of):
        name = topic.replace("/", "_")
        fault = SILENCE.format(topic=topic)
        vendor_args = ["--dds", "cyclonedds"] + sum((["--dds-of", f"{s}={vendor_of(s)}"] for s in t.SERVICES), [])
        run = t.tandem_run(self.scenario, self.root / f"run-{name}", "--mode", "lockstep", "--fault", fault, *vendor_args)
        self.assertEqual(run.returncode, 0, f"tandem run failed:\n{run.stdout}\n{run.stderr}")
        sim = t.tandem_sim(self.scenario, self.root / f"sim-{name}", "--fault", fault)
        self.assertEqual(sim.returncode, 0, sim.stderr)
        run_dir, sim_dir = self.root / f"run-{name}", self.root / f"sim-{name}"

        procs = t.load_json(run_dir / "processes.json")
        t.assert_vendor_libraries(self, procs, lambda p: vendor_of(p["name"]))

        events = lambda d: sorted(t.load_json(d / "summary.json")["failsafe_events"],
                                  key=lambda e: (e["step"], e["service"], e["to"]))
        got, expected = events(run_dir), events(sim_dir)
        service, to = expected_failsafe
        # The silence took effect: the stage after the topic flew its failsafe from 4.5 s on.
        self.assertTrue(any(e["service"] == service and e["to"] == to and 4.5 <= e["t_s"] < 4.6 for e in expected),
                        expected)
        self.assertEqual(got, expected)
        t.assert_same_trajectory(self, sim_dir / "trajectory.csv", run_dir / "trajectory.csv")

    def test_force_bridge_silenced_cyclonedds(self):
        # The admittance follows the person on its own estimate from the sensors.
        self.silence("tandem/human_wrench", ("admittance", "read-sensors"), lambda s: "cyclonedds")

    def test_admittance_silenced_fastdds(self):
        # The position controller follows the person on the bridge's wrench.
        self.silence("tandem/reference", ("position-ctrl", "follow-person"), lambda s: "fastdds")

    def test_position_ctrl_silenced_mixed(self):
        # Nothing reaches the agents: each flies the one local controller.
        self.silence("tandem/setpoint", ("agent-1", "emergency"), lambda s: MIXED.get(s, "cyclonedds"))


if __name__ == "__main__":
    t.main()
