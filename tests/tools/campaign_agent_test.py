"""A lost actuator agent (CTest `campaign_agent_test`, label fault): agent-1 and agent-2 each
killed at 20 times spread over scenarios/paper-mission.yaml (1.5 s to 56.6 s every 2.9 s), in
process (tandem-sim through `tandem campaign`, lockstep), 40 flights judged by verdict.py.

The plant holds the dead agent's last rotor command and reports its wrench; the allocator flies
the other UAV around it and the position controller lands (docs/failsafe.md, "A lost agent").
Before that, 18 of 20 such flights tumbled (tilt up to 179.8 deg, touchdown 10.3 m/s).

Asserted for every cell: no tumble (verdict's tilt <= 30 deg), a normal end with the whole
record, and, before the mission's own landing, the lost-UAV landing reported as a failsafe. Asserted where physics allows it —
the held UAV's thrust F at the kill within 0.5 N of its hover share W / 2, so that the thrust
range left (about 2 F +- 1.6 N: the remaining UAV's own roll moment balances the frozen UAV's
offset thrust, docs/failsafe.md) holds the weight with margin to descend, to brake and to follow
the person — every criterion of the verdict: the lost-UAV landing follows the person, within
1 m of the fault-free path (a kill in mid-push included). The other cells (held during the take-off's or the
landing's acceleration) are the analysis's, not asserted; a kill after the touchdown (rotors
idle) is asserted as well."""

import csv
import json
import os
import shutil
import subprocess
import tempfile
import unittest

from runner_test import BUILD_DIR, SOURCE_DIR

TANDEM = os.path.join(BUILD_DIR, "bin", "tandem")
SCENARIO = os.path.join(SOURCE_DIR, "scenarios", "paper-mission.yaml")
TIMES = "1.5:58:2.9"
LANDING_START_S = 50.0
# config/default.yaml: 2 x 1.4 kg quadrotors + 0.45 kg beam, g = 9.81, k_f = 1e-5.
WEIGHT_N = (2 * 1.4 + 0.45) * 9.81
K_F = 1.0e-5
HOVER_MARGIN_N = 0.5
IDLE_THRUST_N = 1.0   # 4 rotors at w_min = 100 rad/s give 0.4 N


def held_thrust_n(cell):
    """The killed UAV's rotor thrust in the first trajectory row after the kill took effect."""
    uav = int(cell["stage"].split("-")[1])
    t_kill = cell["figures"].get("effective_t_s") or cell["requested_t_s"]
    with open(os.path.join(cell["run_dir"], "trajectory.csv")) as handle:
        for row in csv.DictReader(handle):
            if float(row["t_s"]) >= t_kill + 0.02:
                return sum(K_F * float(row[f"w_{uav}_{j}_radps"]) ** 2 for j in range(1, 5))
    raise AssertionError(f"{cell['spec']}: no trajectory row after the kill")


class CampaignAgentTest(unittest.TestCase):
    def test_a_lost_agent_lands_the_payload(self):
        out = tempfile.mkdtemp(prefix="tandem-campaign-agent-")
        done = subprocess.run(
            [TANDEM, "campaign", "--scenario", SCENARIO, "--out", out, "--stages", "agent-1,agent-2",
             "--kinds", "kill", "--times", TIMES, "--modes", "lockstep",
             "--jobs", os.environ.get("TANDEM_CAMPAIGN_JOBS", "2"), "--quiet"],
            capture_output=True, text=True, timeout=1800, check=False)
        print(done.stdout[-2000:], done.stderr[-2000:], f"(cells in {out})")
        self.assertIn(done.returncode, (0, 1), done.stderr)
        with open(os.path.join(out, "campaign.json")) as handle:
            cells = json.load(handle)["cells"]
        self.assertEqual(len(cells), 2 * 20)
        wrong, analysis = [], []
        for cell in cells:
            reasons = cell["reasons"]
            tilt = cell["figures"].get("max_tilt_deg")
            # No tumble anywhere; a NaN tilt fails (not <= 30).
            if not (tilt is not None and tilt <= 30.0):
                wrong.append(f"{cell['spec']}: max tilt {tilt}")
            ending = [c for c in cell["failed"] if c in ("finite", "exit-code", "diverged", "ended", "steps", "tilt")]
            if ending:
                wrong.append(f"{cell['spec']}: {'; '.join(reasons)}")
            with open(os.path.join(cell["run_dir"], "summary.json")) as handle:
                events = json.load(handle).get("failsafe_events", [])
            # Before the mission's own landing (scenarios/paper-mission.yaml: from 50 s), which
            # brings the payload down itself.
            if cell["requested_t_s"] < LANDING_START_S and not any(e["to"].startswith("land-lost-uav") for e in events):
                wrong.append(f"{cell['spec']}: no land-lost-uav transition")
            held = held_thrust_n(cell)
            # Idle rotors (the kill after the touchdown) hold nothing up: asserted as well.
            idle = held < IDLE_THRUST_N
            if not idle and not abs(2.0 * held - WEIGHT_N) <= 2.0 * HOVER_MARGIN_N:
                analysis.append(f"{cell['spec']}: held {held:.2f} N, {'safe' if cell['safe'] else '; '.join(reasons)}")
                continue
            if not cell["safe"]:
                wrong.append(f"{cell['spec']} (held {held:.2f} N): {'; '.join(reasons)}")
        print("outside the hover margin (not asserted):\n  " + "\n  ".join(analysis))
        print(f"{sum(c['safe'] for c in cells)} of {len(cells)} safe by the verdict")
        self.assertEqual(wrong, [], f"see {out}/campaign.md")
        # The margin must not exempt most of the mission: the kill lands the payload at most times.
        self.assertLessEqual(len(analysis), 8, analysis)
        # Passed: the cells' directories go (about 2 GB per run); a failure above keeps them.
        shutil.rmtree(out)


if __name__ == "__main__":
    unittest.main(verbosity=2)
