"""A lost agent in distributed lockstep equals tandem-sim bit for bit: agent-1 is SIGKILLed in
flight (Cyclone DDS), the plant holds its last rotor command and reports it, the allocator
flies agent-2 around it and the position controller lands (docs/failsafe.md, "A lost agent").
A real kill lands after a step the process happened to answer; `summary.json` says which
(`faults[0].last_answered_step`, from the plant's detection), and `tandem-sim --fault
kill:agent-1@T` with T the next step's time must give the same trajectory bytes."""
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: test-agent-loss
duration_s: 14.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 1.0, force_n: [3.0, 0.0, 0.0]}
"""


class AgentLossEqualsSimulator(unittest.TestCase):
    def test_kill_agent_1_lockstep(self):
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, SCENARIO)
            res = t.tandem_run(scenario, root / "run", "--mode", "lockstep", "--dds", "cyclonedds",
                               "--fault", "kill:agent-1@6")
            self.assertEqual(res.returncode, 0, f"tandem run failed:\n{res.stdout}\n{res.stderr}")
            summary = t.load_json(root / "run" / "summary.json")
            events = summary.get("failsafe_events") or []
            self.assertTrue(any(e["service"] == "plant" and e["to"] == "hold-command" for e in events), events)
            self.assertTrue(any(e["service"] == "position-ctrl" and e["to"] == "land-lost-uav" for e in events), events)
            self.assertIs(summary.get("crashed"), False)
            last = summary["faults"][0]["last_answered_step"]
            self.assertIsInstance(last, int)
            # The runner fires at the first sim-clock reading >= 6 s, which the plant writes after
            # step 5999: agent-1 has answered that one.
            self.assertGreaterEqual(last, 5999)
            # 1 kHz (config/default.yaml): the first step agent-1 did not answer.
            sim = t.tandem_sim(scenario, root / "sim", "--fault", f"kill:agent-1@{(last + 1) / 1000.0:.3f}")
            self.assertEqual(sim.returncode, 0, sim.stderr)
            t.assert_same_trajectory(self, root / "sim" / "trajectory.csv", root / "run" / "trajectory.csv")


if __name__ == "__main__":
    t.main()
