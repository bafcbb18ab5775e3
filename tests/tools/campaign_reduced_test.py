"""The reduced fault campaign (CTest `campaign_reduced_test`, label fault): every stage x
{kill, stop0.2, delay5} x 20 fault times spread over scenarios/paper-mission.yaml, in-process
(tandem-sim --mode lockstep|realtime --fault SPEC), in both modes: 700 flights, and every one
must be safe (docs/failsafe.md, "Fault campaign").

Not in it: the kill of an agent (40 cells), which leaves a UAV frozen at its last command —
the thrust and tilt authority left decide whether a safe landing exists at all
(docs/failsafe.md, "A lost agent"); campaign_agent_test asserts those cells where physics
allows it. The agent's stop 0.2 s and delay 5 ms are in.

It needs tandem-sim's in-process fault simulation (--mode, --fault); without it the
campaign's own check fails with exit code 2 and so does this test."""

import json
import os
import shutil
import subprocess
import tempfile
import unittest

from runner_test import BUILD_DIR, SOURCE_DIR

TANDEM = os.path.join(BUILD_DIR, "bin", "tandem")
SCENARIO = os.path.join(SOURCE_DIR, "scenarios", "paper-mission.yaml")
CHAIN = "force-bridge,admittance,position-ctrl,attitude-ctrl,allocator"
# (stages, kinds): every stage stopped and delayed; every stage but the agent killed.
GRIDS = ((CHAIN + ",agent-1", "stop0.2,delay5"), (CHAIN, "kill"))
# 20 times, every 2.9 s over the 60 s mission (1.5, 4.4, ..., 56.6 s): take-off (before
# 4 s), the pushes and their settling, the landing from 50 s (on the ground at 55 s) and the
# ground after it.
TIMES = "1.5:58:2.9"
LIMIT_S = 3 * 3600


class CampaignReducedTest(unittest.TestCase):
    def test_every_stage_kind_and_time_is_safe(self):
        jobs = os.environ.get("TANDEM_CAMPAIGN_JOBS", "2")
        cells, outs = [], []
        for stages, kinds in GRIDS:
            out = tempfile.mkdtemp(prefix="tandem-campaign-reduced-")
            outs.append(out)
            done = subprocess.run(
                [TANDEM, "campaign", "--scenario", SCENARIO, "--out", out, "--stages", stages,
                 "--kinds", kinds, "--times", TIMES, "--modes", "lockstep,realtime", "--jobs", jobs,
                 "--quiet"], capture_output=True, text=True, timeout=LIMIT_S, check=False)
            print(done.stdout[-4000:], done.stderr[-4000:], f"(cells in {out})")
            self.assertNotEqual(done.returncode, 2, done.stderr)
            with open(os.path.join(out, "campaign.json")) as handle:
                cells += json.load(handle)["cells"]
        self.assertEqual(len(cells), (6 * 2 + 5 * 1) * 20 * 2)
        self.assertEqual({cell["mode"] for cell in cells}, {"lockstep", "realtime"})
        self.assertEqual(len({cell["requested_t_s"] for cell in cells}), 20)
        unsafe = [f"{cell['mode']} {cell['spec']}: {'; '.join(cell['reasons'])}"
                  for cell in cells if not cell["safe"]]
        self.assertEqual(unsafe, [], "unsafe cells (see the campaign.md of each grid)")
        # Passed: the cells' directories go (about 2 GB per run); a failure above keeps them.
        for out in outs:
            shutil.rmtree(out)


if __name__ == "__main__":
    unittest.main(verbosity=2)
