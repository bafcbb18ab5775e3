#!/usr/bin/env python3
"""Real-time scheduling as part of the runtime (config/scheduling.yaml, docs/realtime.md):
every chain service runs SCHED_FIFO with locked memory and its middleware's threads inherit
both, on either vendor; processes.json and summary.json say what the kernel reports; where
the system refuses (no CAP_SYS_NICE, no CAP_IPC_LOCK, the rtprio limit of 0), each service
warns once and flies normally, the same flight bit for bit (lockstep); bad scheduling input
is an error naming it."""
import shutil
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: test-scheduling
duration_s: 3.0
takeoff: {altitude_m: 1.5, duration_s: 2.0}
forces:
  - {start_s: 2.2, duration_s: 0.5, force_n: [3.0, 0.0, 0.0]}
"""
FAST = ("plant", "allocator", "agent-2", "position-ctrl")   # the others Cyclone DDS
OVERLAY = "services:\n  allocator: {priority: 30}\n"
DROP_CAPS = ["setpriv", "--bounding-set", "-sys_nice,-ipc_lock", "--inh-caps", "-sys_nice,-ipc_lock", "--"]
REFUSED = {"real-time scheduling not available": "SCHED_FIFO priority 50 refused",
           "memory not locked": "needs CAP_IPC_LOCK"}


def vendor_of(process):
    return "fastdds" if process["name"] in FAST else "cyclonedds"


class Scheduling(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = t.write_scenario(cls.root, SCENARIO)
        (cls.root / "overlay.yaml").write_text(OVERLAY)
        mixed = [arg for name in FAST for arg in ("--dds-of", f"{name}=fastdds")]
        cls.granted = cls._fly("granted", mixed, env={"TANDEM_SCHED_CONFIG": str(cls.root / "overlay.yaml")})
        cls.refused = cls._fly("refused", mixed, prefix=DROP_CAPS)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    @classmethod
    def _fly(cls, label, extra, prefix=(), env=None):
        out = cls.root / label
        cmd = [*prefix, str(t.BIN / "tandem"), "run", "--scenario", str(cls.scenario), "--out", str(out),
               "--quiet", *extra]
        result = t.run(cmd, timeout=120, env=env)
        assert result.returncode == 0, f"{label}: {result.stderr}"
        return out

    def test_every_service_and_its_middleware_threads_run_fifo_with_locked_memory(self):
        processes = t.load_json(self.granted / "processes.json")
        summary = t.load_json(self.granted / "summary.json")
        self.assertEqual(sorted(p["name"] for p in processes), sorted(t.SERVICES))
        t.assert_vendor_libraries(self, processes, vendor_of)
        for p in processes:
            with self.subTest(service=p["name"]):
                s = p["scheduling"]
                priority = 30 if p["name"] == "allocator" else 50   # the overlay's, else the built-in
                self.assertEqual((s["policy"], s["priority"]), ("SCHED_FIFO", priority), s)
                # Every thread but the signal thread (created before the plan is applied).
                self.assertEqual(s["threads"].get("SCHED_OTHER 0"), 1, s)
                inherited = s["threads"].get(f"SCHED_FIFO {priority}", 0)
                self.assertGreaterEqual(inherited, 4, s)   # the main thread and the middleware's
                self.assertEqual(sum(s["threads"].values()), inherited + 1, s)
                # The prefaulted heap (16 MiB) and the thread stacks are locked.
                self.assertGreater(s["memory_locked_kib"], 16 * 1024, s)
                self.assertEqual(summary["scheduling"][p["name"]], s)
                log = Path(p["log"]).read_text()
                for line in REFUSED:
                    self.assertNotIn(line, log)

    def test_refused_scheduling_warns_once_and_flies_the_same_flight(self):
        processes = t.load_json(self.refused / "processes.json")
        self.assertEqual(len(processes), len(t.SERVICES))
        for p in processes:
            with self.subTest(service=p["name"]):
                s = p["scheduling"]
                self.assertEqual((s["policy"], s["priority"]), ("SCHED_OTHER", 0), s)
                self.assertEqual(set(s["threads"]), {"SCHED_OTHER 0"}, s)
                self.assertEqual(s["memory_locked_kib"], 0, s)
                log = Path(p["log"]).read_text()
                for line, why in REFUSED.items():
                    warnings = [entry for entry in log.splitlines() if line in entry]
                    self.assertEqual(len(warnings), 1, log)
                    self.assertIn(why, warnings[0])
        # Lockstep: the scheduler changes when a step runs, never what it computes.
        granted = (self.granted / "trajectory.csv").read_bytes()
        self.assertGreater(len(granted), 0)
        self.assertEqual((self.refused / "trajectory.csv").read_bytes(), granted)

    def test_bad_scheduling_input_is_an_error_naming_it(self):
        service = str(t.BIN / "tandem-allocator")
        bad_file = self.root / "bad.yaml"
        bad_file.write_text("services: {alocator: {priority: 30}}\n")
        cases = [
            ([service, "--sched-priority", "99"], "--sched-priority"),
            ([service, "--sched-policy", "rr"], "--sched-policy"),
            ([service, "--cpus", "1023"], "cpus [1023]"),
            ([service, "--sched-config", str(bad_file)], "alocator"),
            ([service, "--sched-config", str(self.root / "missing.yaml")], "missing.yaml"),
        ]
        for cmd, named in cases:
            with self.subTest(cmd=cmd[1:]):
                result = t.run([*cmd, "--peer-timeout-s", "5"], timeout=30)
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(named, result.stderr + result.stdout)


if __name__ == "__main__":
    if shutil.which("setpriv") is None:
        raise SystemExit("setpriv (util-linux) is needed")
    t.main()
