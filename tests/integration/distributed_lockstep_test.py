"""Lockstep on the distributed system equals tandem-sim bit for bit (the same trajectory.csv bytes), on Fast DDS
only, Cyclone DDS only and two mixed assignments; each process maps its vendor's library; two
identical runs give byte-identical trajectories. (A lost agent's equality is
distributed_agent_loss_test's.)"""
from pathlib import Path

import tandem_testlib as t

CONTROLLERS = ["admittance", "position-ctrl", "attitude-ctrl", "allocator"]


class LockstepEqualsSimulator(t.AgainstTheSimulator):

    def fly(self, name: str, vendor_args: list[str]) -> Path:
        out = self.root / name
        res = t.tandem_run(self.scenario, out, "--mode", "lockstep", *vendor_args)
        self.assertEqual(res.returncode, 0, f"tandem run failed:\n{res.stdout}\n{res.stderr}")
        return out

    def check(self, out: Path, expected_vendor: dict[str, str]):
        t.assert_same_trajectory(self, self.reference, out / "trajectory.csv")
        procs = t.load_json(out / "processes.json")
        self.assertEqual(sorted(p["name"] for p in procs), sorted(t.SERVICES))
        self.assertEqual(len({p["pid"] for p in procs}), len(t.SERVICES), "pids are not distinct")
        t.assert_vendor_libraries(self, procs, lambda p: expected_vendor[p["name"]])

    def test_fastdds_only(self):
        out = self.fly("fast", ["--dds", "fastdds"])
        self.check(out, {s: "fastdds" for s in t.SERVICES})
        again = self.fly("fast-again", ["--dds", "fastdds"])
        self.assertEqual((out / "trajectory.csv").read_bytes(), (again / "trajectory.csv").read_bytes(),
                         "two identical lockstep runs differ")

    def test_cyclonedds_only(self):
        out = self.fly("cyclone", ["--dds", "cyclonedds"])
        self.check(out, {s: "cyclonedds" for s in t.SERVICES})

    def test_mixed_controllers_on_cyclone(self):
        args = ["--dds", "fastdds"] + sum((["--dds-of", f"{s}=cyclonedds"] for s in CONTROLLERS), [])
        out = self.fly("mixed-controllers", args)
        self.check(out, {s: ("cyclonedds" if s in CONTROLLERS else "fastdds") for s in t.SERVICES})

    def test_mixed_alternating(self):
        vendors = {s: ("fastdds" if i % 2 == 0 else "cyclonedds") for i, s in enumerate(t.SERVICES)}
        args = sum((["--dds-of", f"{s}={v}"] for s, v in vendors.items()), [])
        out = self.fly("mixed-alternating", args)
        self.check(out, vendors)


if __name__ == "__main__":
    t.main()
