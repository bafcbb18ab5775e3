"""`tandem sweep` (docs/worlds.md, "Beyond the paper"): the rules (what holds, where the
threshold lies, how it is bisected) and the command end to end, flying the DART world with a
compliant beam in process (tandem-sim), then `tools/plot --sweep`; bad input is named."""

import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

from runner_test import BUILD_DIR, SOURCE_DIR, TOOLS_DIR

sys.path.insert(0, TOOLS_DIR)

from tandem_cli import sweep  # noqa: E402

TANDEM = os.path.join(BUILD_DIR, "bin", "tandem")
PLOT = os.path.join(TOOLS_DIR, "plot")
SCENARIO = os.path.join(SOURCE_DIR, "scenarios", "push-y.yaml")
STIFFNESS = "plant.dart.beam_stiffness_nm_per_rad"


class Rules(unittest.TestCase):
    def test_a_flight_holds_within_the_factor_without_a_crash(self):
        self.assertTrue(sweep.holds({"max_position_error_m": 0.2, "crashed": False}, 0.1, "max_position_error_m", 2.0))
        self.assertFalse(sweep.holds({"max_position_error_m": 0.21, "crashed": False}, 0.1, "max_position_error_m", 2.0))
        self.assertFalse(sweep.holds({"max_position_error_m": 0.01, "crashed": True}, 0.1, "max_position_error_m", 2.0))
        self.assertFalse(sweep.holds({"max_position_error_m": 0.01, "diverged": True}, 0.1, "max_position_error_m", 2.0))
        # NaN, infinity or a missing figure never hold.
        for bad in (math.nan, math.inf, None):
            self.assertFalse(sweep.holds({"max_position_error_m": bad}, 0.1, "max_position_error_m", 2.0), bad)

    def test_the_threshold_lies_after_the_last_value_that_holds(self):
        points = [{"value": v, "holds": h} for v, h in ((1000, True), (100, True), (10, False), (1, True))]
        last, first = sweep.threshold(points)
        self.assertEqual((last["value"], first["value"]), (100, 10))
        self.assertIsNone(sweep.threshold([{"value": 1, "holds": True}]))
        last, first = sweep.threshold([{"value": 5, "holds": False}])
        self.assertIsNone(last)

    def test_bisection_is_geometric_across_decades_and_componentwise_for_vectors(self):
        self.assertAlmostEqual(sweep.between(1000, 10), 100.0)
        self.assertAlmostEqual(sweep.between(4, 5), 4.5)
        self.assertEqual(sweep.between([0, 0.2, 0], [0, 0.4, 0]), [0.0, 0.30000000000000004, 0.0])
        self.assertIsNone(sweep.between("rigid", 10))
        self.assertAlmostEqual(sweep.x_of([3, 4, 0]), 5.0)
        self.assertIsNone(sweep.x_of("rigid"))


class Command(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="tandem-sweep-")
        self.out = os.path.join(self.tmp.name, "sweep")

    def tearDown(self):
        self.tmp.cleanup()

    def tandem(self, *args):
        return subprocess.run([TANDEM, "sweep", *args], capture_output=True, text=True, timeout=600)

    def test_a_compliant_beam_holds_until_it_folds(self):
        res = self.tandem("--scenario", SCENARIO, "--out", self.out, "--key", STIFFNESS, "--baseline", "rigid",
                          "--value", "1000", "--value", "2", "--refine", "2", "--set", "plant.engine=dart")
        self.assertEqual(res.returncode, 0, res.stderr)
        with open(os.path.join(self.out, "sweep.json"), encoding="utf-8") as handle:
            result = json.load(handle)
        self.assertEqual(result["key"], STIFFNESS)
        self.assertRegex(result["baseline"]["world"], r"^DART 6\.12")
        self.assertGreater(result["reference"], 0.0)
        stiff, soft = result["points"]
        # A stiff hinge flies the rigid beam's flight; a soft one folds the beam.
        self.assertIn("compliant beam 1000 N m/rad", stiff["world"])
        self.assertTrue(stiff["holds"])
        self.assertLess(stiff["max_position_error_m"], 1.1 * result["reference"])
        self.assertFalse(soft["holds"])
        # Bisected twice between 1000 and 2 (geometrically): the threshold is between the
        # last value that held and the first that did not, each flown.
        self.assertEqual(len(result["refined"]), 2)
        found = result["threshold"]
        self.assertGreater(found["last_holding"], found["first_failing"])
        flown = {p["value"]: p["holds"] for p in [*result["points"], *result["refined"]]}
        self.assertTrue(flown[found["last_holding"]])
        self.assertFalse(flown[found["first_failing"]])
        with open(os.path.join(self.out, "sweep.md"), encoding="utf-8") as handle:
            self.assertIn("Threshold: between", handle.read())

        plot = subprocess.run([sys.executable, PLOT, "--sweep", os.path.join(self.out, "sweep.json")],
                              capture_output=True, text=True, timeout=120)
        self.assertEqual(plot.returncode, 0, plot.stderr)
        png = os.path.join(self.out, "sweep.png")
        with open(png, "rb") as handle:
            self.assertEqual(handle.read(8), b"\x89PNG\r\n\x1a\n")

    def test_bad_input_is_named(self):
        res = self.tandem("--scenario", SCENARIO, "--out", self.out, "--key", STIFFNESS, "--baseline", "rigid")
        self.assertEqual(res.returncode, 2)
        self.assertIn("--value", res.stderr)
        res = self.tandem("--scenario", SCENARIO, "--out", self.out, "--key", STIFFNESS, "--baseline", "rigid",
                          "--value", "[1, 2", "--set", "plant.engine=dart")
        self.assertEqual(res.returncode, 2)
        self.assertIn("[1, 2", res.stderr)
        # A value the parameter does not take: tandem-sim's own message, naming the key.
        res = self.tandem("--scenario", SCENARIO, "--out", self.out, "--key", STIFFNESS, "--baseline", "rigid",
                          "--value", "-5", "--set", "plant.engine=dart")
        self.assertEqual(res.returncode, 1)
        self.assertIn(STIFFNESS, res.stderr)
        self.assertIn("-5", res.stderr)
        plot = subprocess.run([sys.executable, PLOT, "--sweep", os.path.join(self.tmp.name, "none.json")],
                              capture_output=True, text=True, timeout=60)
        self.assertEqual(plot.returncode, 2)
        self.assertIn("none.json", plot.stderr)


if __name__ == "__main__":
    unittest.main()
