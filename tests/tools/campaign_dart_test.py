"""The failsafes in the DART world (CTest `campaign_dart_test`, label fault): every chain stage
killed at three moments of scenarios/paper-mission.yaml - the take-off's end, mid-push, the
landing - in process (tandem-sim --set plant.engine=dart), lockstep and realtime: 30 flights in
the engine the controllers were not written from, and every one must be safe by the
campaign's verdict (docs/failsafe.md, "Fault campaign"; docs/worlds.md). The campaign flies
its fault-free baselines in DART too, so a failsafe is judged against the DART flight."""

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
# 4.5 s: just after the take-off; 24.7 s: mid-push (the push of 23.5-25.5 s); 51.0 s: landing.
TIMES = "4.5,24.7,51.0"
LIMIT_S = 1800


class CampaignDartTest(unittest.TestCase):
    def test_every_chain_stage_killed_in_dart_is_safe(self):
        jobs = os.environ.get("TANDEM_CAMPAIGN_JOBS", "2")
        out = tempfile.mkdtemp(prefix="tandem-campaign-dart-")
        done = subprocess.run(
            [TANDEM, "campaign", "--scenario", SCENARIO, "--out", out, "--stages", CHAIN, "--kinds", "kill",
             "--times", TIMES, "--modes", "lockstep,realtime", "--jobs", jobs, "--set", "plant.engine=dart",
             "--quiet"], capture_output=True, text=True, timeout=LIMIT_S, check=False)
        print(done.stdout[-4000:], done.stderr[-4000:], f"(cells in {out})")
        self.assertNotEqual(done.returncode, 2, done.stderr)
        with open(os.path.join(out, "campaign.json")) as handle:
            cells = json.load(handle)["cells"]
        self.assertEqual(len(cells), 5 * 3 * 2)
        self.assertEqual({cell["mode"] for cell in cells}, {"lockstep", "realtime"})
        # Each cell and each fault-free baseline it is judged against flew DART, not the
        # built-in world.
        for mode in ("lockstep", "realtime"):
            with open(os.path.join(out, f"baseline-{mode}", "summary.json")) as handle:
                world = json.load(handle)["world"]
            self.assertTrue(world.startswith("DART "), f"baseline-{mode}: flew {world}")
        for cell in cells:
            with open(os.path.join(cell["run_dir"], "summary.json")) as handle:
                world = json.load(handle)["world"]
            self.assertTrue(world.startswith("DART "), f"{cell['spec']}: flew {world}")
        unsafe = [f"{cell['mode']} {cell['spec']}: {'; '.join(cell['reasons'])}"
                  for cell in cells if not cell["safe"]]
        self.assertEqual(unsafe, [], f"unsafe cells (see {out}/campaign.md)")
        self.assertEqual(done.returncode, 0, done.stdout[-2000:])
        # Passed: the cells' directories go (about 2 GB per run); a failure above keeps them.
        shutil.rmtree(out)


if __name__ == "__main__":
    unittest.main(verbosity=2)
