"""`tandem bench --quick` completes and writes bench.json with every section filled, bench.md
and the figures. Completeness only: no figure is compared with a speed (docs/benchmarks.md)."""
import json
import os
import shutil
import subprocess
import unittest
from pathlib import Path

import tandem_testlib as t

SECTIONS = ("machine", "baseline", "lockstep", "realtime", "scaling", "allocation", "world", "sim",
            "optimisation", "recording")
LIBRARY = {"fastdds": "libfastrtps", "cyclonedds": "libddsc"}


def keys_ending(tree, suffix, path=""):
    """Every (path, value) in the JSON tree whose key ends with suffix."""
    if isinstance(tree, dict):
        for key, value in tree.items():
            where = f"{path}.{key}" if path else key
            if key.endswith(suffix):
                yield where, value
            yield from keys_ending(value, suffix, where)
    elif isinstance(tree, list):
        for i, value in enumerate(tree):
            yield from keys_ending(value, suffix, f"{path}[{i}]")


class BenchQuick(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.out = Path(cls.tmp.__enter__()) / "bench"
        cls.res = subprocess.run([str(t.BIN / "tandem"), "bench", "--quick", "--out", str(cls.out)],
                                 capture_output=True, text=True, timeout=540)
        cls.log = cls.res.stdout[-3000:] + cls.res.stderr[-3000:]
        path = cls.out / "bench.json"
        cls.data = json.loads(path.read_text()) if path.exists() else None

    @classmethod
    def tearDownClass(cls):
        cls.tmp.__exit__(None, None, None)

    def test_completes_and_writes_valid_json(self):
        self.assertEqual(self.res.returncode, 0, self.log)
        self.assertIsNotNone(self.data, "no bench.json: " + self.log)
        self.assertEqual(self.data["failures"], [])
        for section in SECTIONS:
            self.assertIn(section, self.data, f"section {section} missing")
            self.assertNotIn("error", self.data[section], section)
        self.assertTrue(self.data["quick"])
        self.assertTrue((self.out / "bench.md").read_text().startswith("# tandem bench --quick"))
        for figure in ("latency-cdf.png", "steps-vs-n.png"):
            self.assertGreater((self.out / "figures" / figure).stat().st_size, 1000, figure)

    def test_machine_is_described(self):
        m = self.data["machine"]
        self.assertGreaterEqual(m["cores"], 1)
        for key in ("cpu", "kernel", "commit", "qos"):
            self.assertTrue(m[key], key)
        self.assertTrue(any(p.startswith("libfastrtps") for p in m["vendor_packages"]), m["vendor_packages"])
        self.assertTrue(any(p.startswith("libddsc") for p in m["vendor_packages"]), m["vendor_packages"])

    def test_baseline_has_raw_bus_and_ddsperf(self):
        b = self.data["baseline"]
        for vendor in LIBRARY:
            for qos in ("reliable", "best_effort"):
                for kind in ("raw", "bus"):
                    e = b["pingpong"][f"{kind}_{vendor}_{qos}"]
                    self.assertNotIn("error", e)
                    self.assertEqual(e["samples"], self.data["durations"]["pingpong_samples"])
                    self.assertGreater(e["rtt_us"]["p50"], 0)
                    self.assertLessEqual(e["rtt_us"]["p50"], e["rtt_us"]["p99"])
                    self.assertEqual(len(e["rtt_quantiles_us"]), 101)
                self.assertGreater(b["bus_overhead_ratio"][f"{vendor}_{qos}"], 0)
        self.assertGreater(b["ddsperf"]["rtt_us"]["p50"], 0)

    def test_lockstep_rates_and_vendors(self):
        rates = dict(keys_ending(self.data, "steps_per_s"))
        for name in ("cyclonedds", "fastdds", "mixed"):
            self.assertGreater(rates[f"lockstep.{name}.steps_per_s"], 0)
        for name, e in self.data["lockstep"].items():
            self.assertEqual(e["steps"], int(self.data["durations"]["lockstep_s"] * 1000), name)
            self.assertGreater(e["chain_over_raw_bound"], 0, name)
            for segment in e["segments"].values():
                self.assertGreater(segment["p50_us"], 0, name)
        # The vendor each run claims is the library its processes mapped.
        for vendor, library in LIBRARY.items():
            libraries = self.data["lockstep"][vendor]["dds_libraries"]
            self.assertEqual(len(libraries), 1, libraries)
            self.assertTrue(libraries[0].startswith(library), libraries)
        mixed = self.data["lockstep"]["mixed"]["dds_libraries"]
        self.assertEqual(sorted(lib.split(".so")[0] for lib in mixed), ["libddsc", "libfastrtps"], mixed)
        self.assertEqual(self.data["lockstep"]["mixed"]["vendors"]["allocator"], "cyclonedds")
        self.assertEqual(self.data["lockstep"]["mixed"]["vendors"]["plant"], "fastdds")

    def test_realtime_latency_and_process_usage(self):
        for vendor in LIBRARY:
            e = self.data["realtime"][vendor]
            self.assertGreater(e["latency_us"]["samples"], 0, vendor)
            self.assertEqual(len(e["latency_percentiles_us"]), 101)
            self.assertIn("plant", e["processes"])
            self.assertEqual(len(e["processes"]), 8, e["processes"])
            for name, p in e["processes"].items():
                self.assertGreater(p["rss_mb"], 1, name)
                self.assertIsNotNone(p["cpu_percent"], name)
            self.assertTrue(e["dds_libraries"][0].startswith(LIBRARY[vendor]), e["dds_libraries"])

    def test_scaling_in_n(self):
        s = self.data["scaling"]
        self.assertEqual(sorted(s["n"], key=int), ["2", "4", "8"])
        for n, e in s["n"].items():
            self.assertEqual(e["processes"], 6 + int(n))
            self.assertGreater(e["lockstep_steps_per_s"], 0, n)
            # The N-quadrotor vehicle flies: lockstep is deterministic, whatever the load.
            self.assertFalse(e["lockstep_flight"]["crashed"], (n, e["lockstep_flight"]))
            self.assertFalse(e["lockstep_flight"]["diverged"], (n, e["lockstep_flight"]))
            agent_cpu = e["lockstep_cpu"]["agent_mean_us_per_step"]
            self.assertIsNotNone(agent_cpu, (n, e["lockstep_cpu"], e.get("lockstep_processes")))
            self.assertGreater(agent_cpu, 0, n)
            for rate in (500, 1000):
                # Measured, not judged: on a loaded machine N = 8 at 1 kHz may complete no step
                # in time at all (then its latency has no samples, and says so).
                x = e[f"realtime_{rate}hz"]
                self.assertEqual(x["rate_hz"], rate)
                self.assertGreater(x["steps"], 0, (n, rate))
                self.assertIn("samples", x["latency_us"])
                self.assertLessEqual(x["deadline_misses"], x["steps"])
        self.assertEqual(sorted(self.data["allocation"]["allocate_ns"], key=int), ["2", "4", "8", "16"])
        engines = self.data["sim"]["engines"]
        self.assertEqual(sorted(engines), ["builtin", "dart"])
        self.assertTrue(engines["dart"]["world"].startswith("DART "), engines["dart"])
        self.assertTrue(engines["builtin"]["world"].startswith("builtin "), engines["builtin"])
        for engine, e in engines.items():
            self.assertGreater(e["sim_speed_x_realtime"]["median"], 0, engine)

    def test_plant_step_in_each_world(self):
        worlds = self.data["world"]["plant_step_us"]
        self.assertEqual(sorted(worlds), ["builtin_paper", "builtin_rigid_body", "dart"])
        self.assertTrue(worlds["dart"]["world"].startswith("DART "), worlds["dart"])
        for name, w in worlds.items():
            for case in ("hovering", "resting"):
                t = w[case]
                # Measured, not judged: each figure is a positive time, its runs ordered.
                self.assertTrue(0 < t["min"] <= t["median"] <= t["max"], (name, case, t))

    def test_optimisation_before_and_after(self):
        for name, e in self.data["optimisation"]["runs"].items():
            self.assertIn("before", e, name)
            self.assertIn("after", e, name)
            for variant in ("before", "after"):
                self.assertNotIn("error", e[variant], (name, variant))

    def test_recording_without_and_with(self):
        # Completeness, not speed: each variant measured, the recorded run says how much of the
        # flight its file holds (the recorder on Cyclone DDS of a Cyclone DDS chain records all).
        for name, e in self.data["recording"]["runs"].items():
            for variant in ("off", "mcap", "bridge"):
                self.assertIn(variant, e, name)
                self.assertNotIn("error", e[variant], (name, variant))
            self.assertNotIn("recording", e["off"], name)
            self.assertNotIn("bridge_client", e["off"], name)
            # The watched run: the client subscribed to every channel and received the flight.
            client = e["bridge"]["bridge_client"]
            self.assertGreaterEqual(client["channels"], 12, (name, client))
            # (realtime: most of the flight; a quick lockstep flight of ~1 s is half over before
            # the bridge's discovery, once a second, has advertised its topics)
            self.assertGreater(client["state_messages"], (0.5 if name.startswith("realtime") else 0.0) * e["bridge"]["steps"],
                               (name, client))
            self.assertGreater(client["scene_messages"], 0, (name, client))
            held = e["mcap"]["recording"]
            self.assertTrue(held["complete"], (name, held))
            self.assertGreater(held["bytes"], 0, name)
            if name.startswith("lockstep"):
                self.assertEqual(held["state_samples"], e["mcap"]["steps"], (name, held))

    def test_recordings_read_by_an_independent_reader(self):
        # Every MCAP file the bench wrote, read by @mcap/core (indexed and streamed with CRCs,
        # tests/js/read_mcap.cjs): each channel's count in both readers and in the Statistics
        # record equals the project's reader's (`tandem record info`).
        node = shutil.which("node")
        modules = t.BUILD / "js" / "node_modules"
        self.assertIsNotNone(node, "node is not installed (tools/install-deps.sh installs it)")
        self.assertTrue((modules / "@mcap" / "core").is_dir(), f"{modules}: no @mcap/core (tools/test.sh installs it)")
        files = sorted((self.out / "runs").glob("*/recording.mcap"))
        self.assertGreaterEqual(len(files), 2, "the bench wrote no recordings")
        for path in files:
            res = subprocess.run([node, str(t.SOURCE / "tests" / "js" / "read_mcap.cjs"), str(path)], capture_output=True,
                                 text=True, timeout=300, env={**os.environ, "NODE_PATH": str(modules)})
            self.assertEqual(res.returncode, 0, f"{path}: {res.stdout[-2000:]} {res.stderr[-2000:]}")
            seen = json.loads(res.stdout.strip().splitlines()[-1])
            self.assertTrue(seen["footer"] and seen["stream_done"], path)
            info = subprocess.run([str(t.BIN / "tandem"), "record", "info", str(path), "--json"], capture_output=True,
                                  text=True, timeout=300)
            self.assertEqual(info.returncode, 0, info.stderr)
            counts = {x["name"]: x["count"] for x in json.loads(info.stdout)["topics"]}
            self.assertEqual(sorted(seen["channels"]), sorted(counts), path)
            for topic, ch in seen["channels"].items():
                stats = int(seen["statistics"]["channelMessageCounts"][str(ch["id"])])
                self.assertEqual((ch["indexed_count"], ch["stream_count"], stats), (counts[topic],) * 3, (path, topic))


if __name__ == "__main__":
    t.main()
