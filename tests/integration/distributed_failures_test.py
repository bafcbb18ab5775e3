"""Bad input to services and the runner: an unknown vendor, a bad parameter file, and peers
that never appear each end with a clear message; the runner names the failed service and
stops the rest. Also: the force bridge's estimate matches the true human force within the
configured sensor noise (noise and bias on)."""
import math
import os
import signal
import unittest
from pathlib import Path

import tandem_testlib as t


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


class ServiceErrors(unittest.TestCase):
    def test_unknown_vendor_exits_with_clear_message(self):
        res = t.run([str(t.BIN / "tandem-allocator"), "--dds", "opendds"], timeout=30)
        self.assertEqual(res.returncode, 2)
        self.assertIn("unknown DDS vendor 'opendds'", res.stderr)
        self.assertIn("fastdds or cyclonedds", res.stderr)

    def test_bad_params_exit_code_two_names_key(self):
        with t.tempdir() as tmp:
            bad = Path(tmp) / "bad.yaml"
            bad.write_text("plant:\n  arm_length_m: -1\n")
            res = t.run([str(t.BIN / "tandem-position-ctrl"), "--params", str(bad)], timeout=30)
        self.assertEqual(res.returncode, 2)
        self.assertIn("plant.arm_length_m", res.stderr)
        self.assertIn("-1", res.stderr)

    def test_strength_at_the_takeover_strength_is_refused(self):
        # A writer as strong as a backup that took over would never be outranked by it.
        res = t.run([str(t.BIN / "tandem-attitude-ctrl"), "--set", "control.standby.enabled=true",
                     "--ownership-strength", "1000"], timeout=30)
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("--ownership-strength 1000", res.stderr)
        self.assertIn("control.standby.takeover_strength (1000)", res.stderr)

    def test_no_peers_for_too_long(self):
        res = t.run([str(t.BIN / "tandem-attitude-ctrl"), "--peer-timeout-s", "1.5"], timeout=30)
        self.assertEqual(res.returncode, 3, res.stderr)
        self.assertIn("no peers for too long", res.stderr)
        self.assertIn("tandem/", res.stderr)

    def test_runner_reports_failed_service_and_stops_the_rest(self):
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, t.PUSH_SCENARIO)
            res = t.tandem_run(scenario, root / "out", "--dds-of", "allocator=opendds", timeout=120)
            self.assertNotEqual(res.returncode, 0)
            text = res.stdout + res.stderr
            self.assertIn("allocator", text)
            self.assertIn("opendds", text)
            procs = t.load_json(root / "out" / "processes.json") if (root / "out" / "processes.json").exists() else []
            for p in procs:
                if p.get("pid"):
                    self.assertFalse(alive(p["pid"]), f"{p['name']} still running")


class BridgeEstimate(unittest.TestCase):
    def test_estimate_matches_true_force_within_noise(self):
        noise = 0.05
        with t.tempdir() as tmp:
            root = Path(tmp)
            scenario = t.write_scenario(root, t.PUSH_SCENARIO)
            res = t.tandem_run(scenario, root / "out", "--mode", "lockstep",
                               "--set", f"plant.sensors.force_noise_std_n={noise}",
                               "--set", "plant.sensors.noise_seed=7", timeout=300)
            self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
            header, rows = t.read_csv(root / "out" / "trajectory.csv")
        col = {name: i for i, name in enumerate(header)}
        # While the push is on (away from its edges) the gate passes the estimate unchanged.
        errors = []
        for r in rows:
            if 4.05 <= r[col["t_s"]] <= 5.95 and abs(r[col["fh_x_n"]]) > 0:
                for axis in ("x", "y", "z"):
                    errors.append(r[col[f"fh_gated_{axis}_n"]] - r[col[f"fh_{axis}_n"]])
        self.assertGreater(len(errors), 300)
        # Two sensors, each with per-axis noise `noise`: the summed estimate's noise is noise*sqrt(2).
        sigma = noise * math.sqrt(2)
        mean = sum(errors) / len(errors)
        std = math.sqrt(sum((e - mean) ** 2 for e in errors) / len(errors))
        self.assertLess(abs(mean), 3 * sigma / math.sqrt(len(errors)) + 0.01, "estimate is biased")
        self.assertLess(std, 1.3 * sigma)
        self.assertGreater(std, 0.7 * sigma, "noise setting had no effect")
        self.assertLess(max(abs(e) for e in errors), 5 * sigma)


if __name__ == "__main__":
    t.main()
