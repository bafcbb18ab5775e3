"""The fault campaign's other kinds (CTest `campaign_chain_test`, label fault), at 10 times
spread over scenarios/paper-mission.yaml, in process, lockstep: every stage (the force
bridge, admittance, position controller, attitude controller, allocator and an agent) killed
and restarted or delayed by 20 ms, and the chain's stages stopped for 2 s, 50 % of their
samples dropped for 2 s or their samples corrupted for 2 s: every one of these 270 flights
must be safe by the campaign's verdict (docs/failsafe.md, "Fault campaign"; the failsafes that
follow the person are judged against the fault-free flight). campaign_reduced_test holds
kill, stop 0.2 s and delay 5 ms at 20 times in both modes.

Not in it: an agent stopped for 2 s, or its commands dropped or corrupted for 2 s — its UAV
(or, for a bus fault on the keyed tandem/rotor_cmd, every UAV) flies a frozen command for up to
2 s, which is the physics of a lost agent (docs/failsafe.md, "A lost agent")."""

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
GRIDS = ((CHAIN + ",agent-1", "kill+restart,delay20"), (CHAIN, "stop2,drop50,corrupt"))
TIMES = "1.5:58:5.8"   # 10 times: take-off, the pushes and their settling, the landing, the ground


class CampaignChainTest(unittest.TestCase):
    def test_the_other_kinds_are_safe(self):
        cells, outs = [], []
        for stages, kinds in GRIDS:
            out = tempfile.mkdtemp(prefix="tandem-campaign-kinds-")
            outs.append(out)
            done = subprocess.run(
                [TANDEM, "campaign", "--scenario", SCENARIO, "--out", out, "--stages", stages,
                 "--kinds", kinds, "--times", TIMES, "--modes", "lockstep",
                 "--jobs", os.environ.get("TANDEM_CAMPAIGN_JOBS", "2"), "--quiet"],
                capture_output=True, text=True, timeout=3600, check=False)
            print(done.stdout[-2000:], done.stderr[-2000:], f"(cells in {out})")
            self.assertNotEqual(done.returncode, 2, done.stderr)
            with open(os.path.join(out, "campaign.json")) as handle:
                cells += json.load(handle)["cells"]
        self.assertEqual(len(cells), (6 * 2 + 5 * 3) * 10)
        self.assertEqual(len({cell["requested_t_s"] for cell in cells}), 10)
        unsafe = [f"{cell['spec']}: {'; '.join(cell['reasons'])}" for cell in cells if not cell["safe"]]
        self.maxDiff = None
        self.assertEqual(unsafe, [], "unsafe cells (see the campaign.md of each grid)")
        # Passed: the cells' directories go (about 2 GB per run); a failure above keeps them.
        for out in outs:
            shutil.rmtree(out)

if __name__ == "__main__":
    unittest.main(verbosity=2)
