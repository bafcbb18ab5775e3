"""One validation, up front, with the services' own C++ validators (label integration): tandem
run and tandem up check every service's configuration (`--check`) before they start any, so
that a bad parameter or scenario exits 2 naming it and nothing starts; every usage error of a
Tandem program exits 2."""
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = "name: validation\nduration_s: 1.0\ntakeoff: {altitude_m: 1.5, duration_s: 0.5}\n"


class UpFront(unittest.TestCase):
    def refused(self, scenario_text, *extra):
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, scenario_text)
            res = t.tandem_run(scenario, root / "out", "--dds", "cyclonedds", *extra, timeout=120)
            self.assertEqual(res.returncode, 2, res.stdout[-2000:] + res.stderr[-2000:])
            self.assertFalse((root / "out" / "logs").exists(), "a service was started")
            self.assertFalse((root / "out" / "processes.json").exists(), "a service was started")
        return res.stderr

    def test_a_bad_parameter_is_refused_before_anything_starts(self):
        err = self.refused(SCENARIO, "--set", "control.position.kv_initial=[1,2]")
        self.assertIn("refuses its configuration", err)
        self.assertIn("key 'control.position.kv_initial': value [1, 2] has 2 elements: expected a list of 3 numbers",
                      err)

    def test_a_bad_scenario_is_refused_before_anything_starts(self):
        err = self.refused(SCENARIO.replace("duration_s: 1.0", "duration_s: -2"))
        self.assertIn("refuses its configuration", err)
        self.assertIn("duration_s", err)
        self.assertIn("-2", err)

    def test_a_good_configuration_passes_every_check(self):
        # The plant and the admittance read the scenario; the others do not take one.
        for program in ("tandem-plant", "tandem-admittance", "tandem-allocator", "tandem-actuator-agent",
                        "tandem-recorder"):
            with t.tempdir() as tmp:
                scenario = t.write_scenario(Path(tmp), SCENARIO)
                extra = {"tandem-recorder": ["--output", str(Path(tmp) / "r.mcap")],
                         "tandem-plant": ["--scenario", str(scenario)],
                         "tandem-admittance": ["--scenario", str(scenario)],
                         "tandem-actuator-agent": ["--uav", "1"]}.get(program, [])
                res = t.run([str(t.BIN / program), "--check", *extra], timeout=60)
                self.assertEqual(res.returncode, 0, f"{program}: {res.stderr}")
                self.assertEqual(res.stdout, "", program)


class UsageErrors(unittest.TestCase):
    def test_every_program_exits_2_on_a_usage_error(self):
        cases = [[str(t.BIN / "tandem-monitor"), "hz"],                     # no topic (CLI11: 106)
                 [str(t.BIN / "tandem-monitor"), "list", "--no-such-option"],
                 [str(t.BIN / "tandem-sim"), "--out"],
                 [str(t.BIN / "tandem-faultspec")],
                 [str(t.BIN / "tandem-netdelay"), "--bogus"],
                 [str(t.BIN / "tandem-record-derive")],
                 [str(t.BIN / "tandem-plant")],                             # no --scenario
                 [str(t.BIN / "tandem"), "monitor", "hz"]]
        for argv in cases:
            res = t.run(argv, timeout=60)
            self.assertEqual(res.returncode, 2, f"{' '.join(argv)}: {res.returncode} {res.stderr[-500:]}")
            self.assertTrue(res.stderr.strip() or res.stdout.strip(), f"{' '.join(argv)}: no message")

    def test_help_exits_0(self):
        for program in ("tandem-monitor", "tandem-sim", "tandem-plant", "tandem-faultspec"):
            res = t.run([str(t.BIN / program), "--help"], timeout=60)
            self.assertEqual(res.returncode, 0, program)
            self.assertIn("--", res.stdout, program)


if __name__ == "__main__":
    t.main()
