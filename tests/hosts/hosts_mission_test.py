"""The paper mission across five hosts, each a network namespace (tandem run --hosts): the
default layout of deploy/hosts.yaml (ground station, flight computer, one host per UAV,
simulator), the services on the lan profile bound to their host's address.

- lockstep on Fast DDS with unicast peers (no multicast), on Cyclone DDS with multicast
  discovery, and mixed (alternating vendors) with unicast peers: each equals tandem-sim bit
  for bit (the same trajectory.csv bytes);
- realtime on Cyclone DDS: completes, final position within 2 cm of tandem-sim's;
- every process maps its vendor's library and runs on its host's address; after each run
  nothing of it is left (namespaces, links, qdiscs, processes).

The three lockstep runs go in parallel: their namespaces isolate them completely (each run
its own bridge, addresses and DDS traffic)."""
import concurrent.futures
import math
import sys
import unittest
from pathlib import Path

import tandem_testlib as t

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hosts_testlib as h  # noqa: E402

SCENARIO = t.SOURCE / "scenarios" / "paper-mission.yaml"
# Lockstep waits for each step's inputs at most lockstep_input_timeout_ms (200 ms) before it
# decides without them (failsafe). On a shared, overloaded 2-core machine running three
# systems at once a hop can stall longer than that, and a step decided without its input
# is no longer the simulator's step: the equality test gives the chain 5 s per hop instead.
# (The failsafe itself is tested in tests/fault and tests/hosts/hosts_faults_test.py.)
PATIENT = ["--set", "control.failsafe.lockstep_input_timeout_ms=5000"]
MIXED = {s: ("fastdds" if i % 2 == 0 else "cyclonedds") for i, s in enumerate(t.SERVICES)}


def vendor_args(vendors: dict[str, str]) -> list[str]:
    return sum((["--dds-of", f"{s}={v}"] for s, v in vendors.items()), [])


class PaperMissionAcrossHosts(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        sim = t.tandem_sim(SCENARIO, cls.root / "sim", *PATIENT)
        assert sim.returncode == 0, sim.stderr
        cls.reference = cls.root / "sim" / "trajectory.csv"
        cls.sim_summary = t.load_json(cls.root / "sim" / "summary.json")
        cls.before = set(h.namespaces())

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def fly(self, name: str, discovery: str, mode: str, vendors: dict[str, str]):
        out = self.root / name
        patience = PATIENT if mode == "lockstep" else []
        res = t.tandem_run(SCENARIO, out, "--mode", mode, *patience, "--hosts",
                           str(h.hosts_file(self.root, discovery)), "--log-level", "info",
                           *vendor_args(vendors), timeout=800)
        return out, res

    def check_run(self, out: Path, res, vendors: dict[str, str], discovery: str):
        self.assertEqual(res.returncode, 0, f"tandem run failed:\n{res.stdout}\n{res.stderr}")
        procs = {p["name"]: p for p in t.load_json(out / "processes.json")}
        self.assertEqual(sorted(procs), sorted(t.SERVICES))
        self.assertEqual(len({p["host"] for p in procs.values()}), 5, "expected five hosts")
        prefix = h.run_prefix(out)
        networks = h.service_network_lines(out)
        for name, p in procs.items():
            host, address = h.LAYOUT[name]
            self.assertEqual(p["host"], host, p)
            self.assertEqual(p["command"][:4], ["ip", "netns", "exec", prefix + host], p)
            vendor = vendors[name]
            other = "cyclonedds" if vendor == "fastdds" else "fastdds"
            self.assertIn(t.VENDOR_LIBRARY[vendor], p["dds_library"] or "", p)
            self.assertNotIn(t.VENDOR_LIBRARY[other], " ".join(p["dds_libraries_mapped"]), p)
            # The service itself says where its participant is bound.
            self.assertTrue(networks[name].startswith(f"lan on {address}"),
                            f"{name}: {networks[name]!r}")
            if discovery == "peers":
                self.assertIn("peers 198.18.0.10 198.18.0.20 198.18.0.31 198.18.0.32 "
                              "198.18.0.40", networks[name])
            else:
                self.assertIn("multicast discovery", networks[name])
        self.assertEqual(h.leftovers(prefix), {}, "the run left something behind")

    def test_lockstep_fast_cyclone_mixed_equal_the_simulator(self):
        runs = {"fast-peers": ("peers", {s: "fastdds" for s in t.SERVICES}),
                "cyclone-multicast": ("multicast", {s: "cyclonedds" for s in t.SERVICES}),
                "mixed-peers": ("peers", MIXED)}
        with concurrent.futures.ThreadPoolExecutor(max_workers=3) as pool:
            futures = {name: pool.submit(self.fly, name, discovery, "lockstep", vendors)
                       for name, (discovery, vendors) in runs.items()}
            results = {name: future.result() for name, future in futures.items()}
        for name, (out, res) in results.items():
            discovery, vendors = runs[name]
            with self.subTest(run=name):
                self.check_run(out, res, vendors, discovery)
                summary = t.load_json(out / "summary.json")
                t.assert_same_trajectory(self, self.reference, out / "trajectory.csv",
                                         f"{name}: differs from tandem-sim (failsafe events "
                                         f"{summary.get('failsafe_events')})")
                print(f"{name}: the same bytes as tandem-sim; "
                      f"{summary['timing']['steps_per_s']:.0f} steps/s "
                      f"(three runs in parallel, shared machine)")
        self.assertEqual(set(h.namespaces()) - self.before, set())

    def test_realtime_cyclone_completes(self):
        vendors = {s: "cyclonedds" for s in t.SERVICES}
        out, res = self.fly("realtime", "multicast", "realtime", vendors)
        self.check_run(out, res, vendors, "multicast")
        summary = t.load_json(out / "summary.json")
        self.assertFalse(summary["crashed"])
        final = summary["final_position_m"]
        expected = self.sim_summary["final_position_m"]
        error = math.dist(final, expected)
        lat = summary["timing"]["state_to_rotor_cmd_latency_us"]
        print(f"realtime across hosts: final position {final}, tandem-sim {expected}, "
              f"error {100 * error:.2f} cm; latency p50 {lat['p50']:.0f} us p99 {lat['p99']:.0f} us; "
              f"deadline misses {summary['timing']['deadline_misses']} (shared machine)")
        self.assertLess(error, 0.02)


if __name__ == "__main__":
    t.main()
