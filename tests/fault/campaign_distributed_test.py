"""A distributed sample of the fault campaign agrees with the in-process verdicts (CTest
`campaign_distributed_test`, label fault).

`tandem campaign --distributed --sample 3` flies three cells of the paper mission
(scenarios/paper-mission.yaml) as real processes in lockstep — a SIGKILL at 24.7 s, in the
middle of the second forward push (the sample's seed picks the admittance and agent-1 on
Cyclone DDS, the position controller in the mixed system, whose other services run Fast DDS)
— and the same cells fly in
process (tandem-sim --fault). Asserted for every cell: it is safe by verdict.py in both, the
two verdicts agree criterion by criterion, each process of the distributed run mapped its
vendor's library and not the other's, and the kill took effect (the run's record gives the
last step the killed stage answered). A SIGKILL lands a few steps after the requested time in
the distributed run, so the figures are compared, not the bytes (bit-for-bit equality of a
deterministic fault is distributed_agent_loss_test's and tandem-sim's own tests')."""
import json
import os
import subprocess
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = t.SOURCE / "scenarios" / "paper-mission.yaml"
GRID = ["--stages", "admittance,position-ctrl,agent-1", "--kinds", "kill", "--times", "24.7",
        "--modes", "lockstep"]
# Fast DDS alone is left out for time (its lockstep is the slowest, docs/benchmarks.md); the
# mixed system runs Fast DDS in every service but the position controller and the allocator.
VENDORS = "cyclonedds,mixed"
SAMPLE, SEED = 3, 23   # seed 23: the admittance and agent-1 on Cyclone DDS, the position controller mixed
# The same cell flown twice: the distributed kill lands up to a few periods later (and the
# processes' scheduling moves it by a step or two), which moves the figures by centimetres.
DEVIATION_AGREEMENT_M = 0.1


def campaign(out: Path, *extra: str) -> list[dict]:
    argv = [str(t.BUILD / "bin" / "tandem"), "campaign", "--scenario", str(SCENARIO),
            "--out", str(out), *GRID, "--quiet", *extra]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=1500, check=False)
    print(" ".join(argv), "\n", done.stdout[-1500:], done.stderr[-1500:])
    assert done.returncode in (0, 1), f"tandem campaign exited {done.returncode}: {done.stderr}"
    return json.loads((out / "campaign.json").read_text())["cells"]


class DistributedSampleAgrees(unittest.TestCase):
    def test_the_distributed_sample_agrees_with_the_in_process_verdicts(self):
        tmp = t.tempdir()
        root = Path(tmp.name)
        distributed = campaign(root / "distributed", "--distributed", "--dds", VENDORS,
                               "--sample", str(SAMPLE), "--seed", str(SEED), "--jobs", "1",
                               "--domain", os.environ.get("TANDEM_DOMAIN_ID", "180"))
        in_process = {(c["stage"], c["kind"], c["requested_t_s"], c["mode"]): c
                      for c in campaign(root / "in-process", "--jobs", "2")}
        self.assertEqual(len(distributed), SAMPLE)
        self.assertGreaterEqual(len({c["vendor"] for c in distributed}), 2, distributed)
        for cell in distributed:
            with self.subTest(cell=f"{cell['spec']} {cell['vendor']}"):
                twin = in_process[(cell["stage"], cell["kind"], cell["requested_t_s"], cell["mode"])]
                self.assertTrue(cell["safe"], cell["reasons"])
                self.assertTrue(twin["safe"], twin["reasons"])
                self.assertEqual(cell["failed"], twin["failed"])
                for name in ("max_deviation_m", "max_tilt_deg", "touchdown_speed_mps"):
                    ours, theirs = cell["figures"][name], twin["figures"][name]
                    print(f"{cell['spec']} {cell['vendor']}: {name} distributed {ours} in process {theirs}")
                ours, theirs = cell["figures"]["max_deviation_m"], twin["figures"]["max_deviation_m"]
                self.assertIsNotNone(ours)
                self.assertIsNotNone(theirs)
                self.assertLessEqual(abs(ours - theirs), DEVIATION_AGREEMENT_M)   # NaN fails
                run_dir = Path(cell["run_dir"])
                summary = t.load_json(run_dir / "summary.json")
                fault = summary["faults"][0]
                self.assertIsNotNone(fault.get("last_answered_step"), fault)
                self.check_vendors(run_dir, cell["vendor"])
        tmp.cleanup()

    def check_vendors(self, run_dir: Path, vendor: str):
        procs = t.load_json(run_dir / "processes.json")
        vendors = {p["vendor"] for p in procs}
        self.assertEqual(vendors, {"cyclonedds", "fastdds"} if vendor == "mixed" else {vendor}, procs)
        t.assert_vendor_libraries(self, procs, lambda p: p["vendor"])


if __name__ == "__main__":
    t.main()
