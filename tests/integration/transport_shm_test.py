#!/usr/bin/env python3
"""`--transport shm` (docs/realtime.md, "Shared memory"): Fast DDS's same-host shared-memory
transport carries the user data, UDP stays on 127.0.0.1 for discovery and for the peers that
lack it (Cyclone DDS processes, which warn once and use UDP loopback). Each flight runs in a
network namespace of its own (unshare --net), so that the UDP datagram count of
/proc/net/snmp is that flight's alone; lockstep flies the same flight bit for bit either way."""
import shutil
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: test-transport
duration_s: 3.0
takeoff: {altitude_m: 1.5, duration_s: 2.0}
forces:
  - {start_s: 2.2, duration_s: 0.5, force_n: [3.0, 0.0, 0.0]}
"""
CYCLONE = ("admittance", "agent-1")   # in the mixed flights; the others Fast DDS
WARNING = "transport shm: Cyclone DDS's shared memory (iceoryx) is not integrated yet"
# Inside the new namespace: lo up, the datagram count before and after the flight.
COUNTING = ('ip link set lo up && awk "/^Udp:/{getline; print \\$2; exit}" /proc/net/snmp && "$@"; rc=$?; '
            'awk "/^Udp:/{getline; print \\$2; exit}" /proc/net/snmp; exit $rc')


class SharedMemoryTransport(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = t.write_scenario(cls.root, SCENARIO)
        mixed = [arg for name in CYCLONE for arg in ("--dds-of", f"{name}=cyclonedds")]
        cls.flights = {}
        for label, extra in (("fast-udp", ["--transport", "udp"]), ("fast-shm", ["--transport", "shm"]),
                             ("mixed-udp", ["--transport", "udp", *mixed]), ("mixed-shm", ["--transport", "shm", *mixed])):
            cls.flights[label] = cls._fly(label, extra)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    @classmethod
    def _fly(cls, label, extra):
        out = cls.root / label
        cmd = ["unshare", "--net", "sh", "-c", COUNTING, "sh", str(t.BIN / "tandem"), "run", "--scenario",
               str(cls.scenario), "--out", str(out), "--quiet", "--dds", "fastdds", *extra]
        result = t.run(cmd, timeout=120)
        assert result.returncode == 0, f"{label}: {result.stderr}"
        before, after = (int(line) for line in result.stdout.split())
        return out, after - before

    def test_shared_memory_carries_the_fast_dds_user_data(self):
        (udp_out, udp_datagrams), (shm_out, shm_datagrams) = self.flights["fast-udp"], self.flights["fast-shm"]
        self.assertGreater(udp_datagrams, 10000)   # some 30 samples a step over UDP
        # What is left over UDP is discovery and the reliable protocol's heartbeats.
        self.assertLess(shm_datagrams, udp_datagrams / 10, (shm_datagrams, udp_datagrams))
        t.assert_vendor_libraries(self, t.load_json(shm_out / "processes.json"), lambda p: "fastdds")
        self.assertEqual((shm_out / "trajectory.csv").read_bytes(), (udp_out / "trajectory.csv").read_bytes())

    def test_cyclone_processes_of_a_mixed_system_stay_on_udp_and_say_so(self):
        (udp_out, udp_datagrams), (shm_out, shm_datagrams) = self.flights["mixed-udp"], self.flights["mixed-shm"]
        processes = t.load_json(shm_out / "processes.json")
        t.assert_vendor_libraries(self, processes, lambda p: "cyclonedds" if p["name"] in CYCLONE else "fastdds")
        for p in processes:
            with self.subTest(service=p["name"]):
                warnings = [line for line in Path(p["log"]).read_text().splitlines() if WARNING in line]
                self.assertEqual(len(warnings), 1 if p["name"] in CYCLONE else 0, warnings)
        # Fast DDS pairs use shared memory, every pair with a Cyclone DDS process UDP.
        self.assertLess(shm_datagrams, udp_datagrams, (shm_datagrams, udp_datagrams))
        self.assertGreater(shm_datagrams, self.flights["fast-shm"][1], (shm_datagrams, self.flights["fast-shm"][1]))
        self.assertEqual((shm_out / "trajectory.csv").read_bytes(), (udp_out / "trajectory.csv").read_bytes())

    def test_an_unknown_transport_is_an_error_naming_it(self):
        result = t.run([str(t.BIN / "tandem-allocator"), "--transport", "tcp"], timeout=30)
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("--transport", result.stderr + result.stdout)
        result = t.run([str(t.BIN / "tandem-allocator"), "--peer-timeout-s", "2"], timeout=30, env={"TANDEM_TRANSPORT": "tcp"})
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("TANDEM_TRANSPORT", result.stderr)


if __name__ == "__main__":
    if shutil.which("unshare") is None:
        raise SystemExit("unshare (util-linux) is needed")
    t.main()
