"""The reduced fault campaign (CTest `campaign_reduced_test`, label fault): every stage x
{kill, stop0.2, delay5} x 20 fault times spread over scenarios/paper-mission.yaml, in-process
(tandem-sim --mode lockstep|realtime --fault SPEC), in both modes, and every cell must be safe
(docs/failsafe.md, "Fault campaign").

It needs tandem-sim's in-process fault simulation (--mode, --fault); without it the
campaign's own check fails with exit code 2 and so does this test."""

import json
import os
import subprocess
import tempfile
import unittest

from runner_test import BUILD_DIR, SOURCE_DIR

TANDEM = os.path.join(BUILD_DIR, "bin", "tandem")
SCENARIO = os.path.join(SOURCE_DIR, "scenarios", "paper-mission.yaml")
STAGES = "force-bridge,admittance,position-ctrl,attitude-ctrl,allocator,agent-1"
KINDS = "kill,stop0.2,delay5"
# 20 times, every 2.9 s over the 60 s mission (1.5, 4.4, ..., 56.6 s): take-off (before
# 4 s), the pushes and their settling, the landing from 50 s (on the ground at 55 s) and the
# ground after it.
TIMES = "1.5:58:2.9"
LIMIT_S = 3 * 3600


class CampaignReducedTest(unittest.TestCase):
    def test_every_stage_kind_and_time_is_safe(self):
        out = tempfile.mkdtemp(prefix="tandem-campaign-reduced-")
        jobs = os.environ.get("TANDEM_CAMPAIGN_JOBS", "2")
        done = subprocess.run(
            [TANDEM, "campaign", "--scenario", SCENARIO, "--out", out, "--stages", STAGES,
             "--kinds", KINDS, "--times", TIMES, "--modes", "lockstep,realtime", "--jobs", jobs,
             "--quiet"], capture_output=True, text=True, timeout=LIMIT_S, check=False)
        print(done.stdout[-4000:], done.stderr[-4000:], f"(cells in {out})")
        self.assertNotEqual(done.returncode, 2, done.stderr)
        with open(os.path.join(out, "campaign.json")) as handle:
            document = json.load(handle)
        self.assertEqual(len(document["cells"]), 6 * 3 * 20 * 2)
        self.assertEqual({cell["mode"] for cell in document["cells"]}, {"lockstep", "realtime"})
        self.assertEqual(len({cell["requested_t_s"] for cell in document["cells"]}), 20)
        unsafe = [f"{cell['spec']}: {'; '.join(cell['reasons'])}"
                  for cell in document["cells"] if not cell["safe"]]
        self.assertEqual(unsafe, [], f"unsafe cells (see {out}/campaign.md)")
        self.assertEqual(done.returncode, 0, done.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
