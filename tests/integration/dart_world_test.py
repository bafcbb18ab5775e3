"""The DART world distributed (docs/worlds.md): a lockstep run of the 8 processes with
`--set plant.engine=dart` equals `tandem-sim` with the DART world bit for bit, on Fast DDS and
on Cyclone DDS; the plant process really mapped DART's library and its vendor's only; the
summary names the engine; and a bad engine is an error naming the key, the value and what was
expected."""
import subprocess
import time
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: test-dart
duration_s: 9.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
"""
DART = ["--set", "plant.engine=dart"]
DART_LIBRARY = "libdart.so"


class DartWorld(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = t.write_scenario(cls.root, SCENARIO)
        res = t.tandem_sim(cls.scenario, cls.root / "sim", *DART)
        assert res.returncode == 0, res.stderr
        cls.sim = cls.root / "sim"

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def fly(self, vendor: str) -> Path:
        """A lockstep run; while it flies, the plant's mapped libraries are read from /proc."""
        out = self.root / vendor
        cmd = [str(t.BIN / "tandem"), "run", "--scenario", str(self.scenario), "--out", str(out), "--mode", "lockstep",
               "--dds", vendor, "--quiet", *DART]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        plant_maps = ""
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline and DART_LIBRARY not in plant_maps:
            for pid in subprocess.run(["pgrep", "-f", "tandem-plant"], capture_output=True, text=True).stdout.split():
                try:
                    maps = Path(f"/proc/{pid}/maps").read_text()
                except OSError:
                    continue
                if t.VENDOR_LIBRARY[vendor] in maps:
                    plant_maps = maps
            time.sleep(0.05)
        out_text, err_text = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
        self.assertEqual(proc.returncode, 0, out_text + err_text)
        self.assertIn(DART_LIBRARY, plant_maps, "the plant did not map DART's library")
        procs = t.load_json(out / "processes.json")
        t.assert_vendor_libraries(self, procs, lambda p: vendor)
        return out

    def check(self, out: Path):
        summary = t.load_json(out / "summary.json")
        self.assertRegex(summary["world"], r"^DART 6\.12")
        self.assertEqual(summary["world"], t.load_json(self.sim / "summary.json")["world"])
        self.assertIs(summary["crashed"], False)
        t.assert_same_trajectory(self, self.sim / "trajectory.csv", out / "trajectory.csv")

    def test_lockstep_cyclonedds_equals_tandem_sim(self):
        self.check(self.fly("cyclonedds"))

    def test_lockstep_fastdds_equals_tandem_sim(self):
        self.check(self.fly("fastdds"))

    def test_the_dart_world_is_not_the_builtin_one(self):
        # The same flight in the built-in world differs (the engines are not the same code).
        res = t.tandem_sim(self.scenario, self.root / "builtin")
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertNotEqual((self.root / "builtin" / "trajectory.csv").read_bytes(),
                            (self.sim / "trajectory.csv").read_bytes())
        self.assertRegex(t.load_json(self.root / "builtin" / "summary.json")["world"], r"^builtin")

    def test_a_bad_engine_is_named(self):
        res = t.tandem_sim(self.scenario, self.root / "bad", "--set", "plant.engine=ode")
        self.assertNotEqual(res.returncode, 0)
        self.assertIn("plant.engine", res.stderr)
        self.assertIn("ode", res.stderr)
        self.assertIn("dart", res.stderr)


if __name__ == "__main__":
    t.main()
