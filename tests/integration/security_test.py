"""DDS Security on each vendor, with real processes on loopback-only DDS:

- a secure lockstep run equals the insecure one bit for bit (the same trajectory.csv bytes), and every service reports
  security active on its participant;
- three intruders try to publish human forces, force-torque readings and rotor commands
  during a secure run: one without a certificate, one with a certificate (and permissions)
  from another CA, one with a valid Tandem identity whose grant lacks those topics. None of
  their samples reaches a service (their writers match no reader, the services' input counts
  are unchanged) and the trajectory is bitwise that of the secure run without them;
- an expired identity certificate and a permissions grant whose validity ended are refused
  with a message saying so, and a grant missing a topic the service uses stops it naming the
  topic (least privilege is checked against the services' real endpoints);
- each agent is granted only its own UAV's allocation topic: agent-1's identity gets a reader on
  tandem/allocation/uav1 and is refused one on tandem/allocation/uav2.
The control case: the same intruder program, listening only, does see the services'
heartbeats in the insecure run."""
import json
import re
import signal
import subprocess
import time
import unittest
from pathlib import Path

import tandem_testlib as t

SCENARIO = """
name: security
duration_s: 2.5
takeoff: {altitude_m: 1.0, duration_s: 1.0}
forces:
  - {start_s: 1.2, duration_s: 0.8, force_n: [3.0, 0.0, 0.0]}
"""
INTRUDER = t.BUILD / "tests" / "security_intruder"
ATTACKED = ["tandem/human_wrench", "tandem/ft_raw", "tandem/rotor_cmd"]


def tandem(*args: str) -> subprocess.CompletedProcess:
    return t.run([str(t.BIN / "tandem"), *args], timeout=120)


class Intruder:
    def __init__(self, vendor: str, name: str, *args: str):
        self.proc = subprocess.Popen([str(INTRUDER), "--dds", vendor, "--name", name,
                                      "--duration-s", "300", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def stop(self) -> dict:
        self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=60)
        assert self.proc.returncode == 0, err
        return json.loads(out.strip().splitlines()[-1])


class Security(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = t.tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = t.write_scenario(cls.root, SCENARIO)
        cls.ks, cls.rogue = cls.root / "ks", cls.root / "rogue"
        cls.keystore("create", cls.ks, "create", cls.rogue)
        topics = lambda kind, names: sum(([kind, n] for n in names), [])  # noqa: E731
        cls.keystore(
            # A valid Tandem identity allowed only to watch heartbeats.
            "add-service", cls.ks, "intruder", *topics("--subscribes", ["tandem/heartbeat"]),
            # Another CA's "agent-1", granted (by that CA) every attacked topic.
            "add-service", cls.rogue, "agent-1", *topics("--publishes", ATTACKED),
            *topics("--subscribes", ["tandem/heartbeat"]),
            # The allocator's grant, with an expired certificate / an ended grant.
            "add-service", cls.ks, "expired-cert", "--cert-not-after", "2021-01-01",
            "--grant-not-after", "2099-01-01", *cls.allocator_grant(),
            "add-service", cls.ks, "expired-grant", "--grant-not-after", "2021-01-01",
            *cls.allocator_grant(),
            # The admittance's grant without the topic it publishes.
            "add-service", cls.ks, "narrow", *topics("--publishes", ["tandem/heartbeat", "tandem/status"]),
            *topics("--subscribes", ["tandem/human_wrench"]))

    @classmethod
    def keystore(cls, *commands):
        """Run several `tandem keystore` commands at once (openssl waits on a busy machine)."""
        calls, current = [], []
        for item in commands:
            if item in ("create", "add-service") and current:
                calls.append(current)
                current = []
            current.append(str(item))
        calls.append(current)
        procs = [subprocess.Popen([str(t.BIN / "tandem"), "keystore", *c], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for c in calls]
        for call, proc in zip(calls, procs):
            out, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, f"tandem keystore {' '.join(call)}: {err}"

    @staticmethod
    def allocator_grant():
        return ["--publishes", "tandem/allocation/uav1", "--publishes", "tandem/allocation/uav2",
                "--publishes", "tandem/heartbeat",
                "--publishes", "tandem/status", "--subscribes", "tandem/wrench_cmd"]

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    # ------------------------------------------------------------------ helpers

    def fly(self, vendor: str, name: str, *extra: str) -> Path:
        out = self.root / f"{vendor}-{name}"
        started = time.monotonic()
        # A lockstep stage waits 200 ms of wall time for an input before it counts as lost; on
        # a machine this busy (8 processes, handshakes, other builds) that can pass, and the
        # failsafe would then change the trajectory for reasons that have nothing to do with
        # security. The comparison is about security, so the wait is longer here (not much
        # longer: a stage blocked in that wait at the end of the run only sees the stop request
        # when it runs out, and the runner escalates to SIGTERM after a few seconds).
        res = t.tandem_run(self.scenario, out, "--mode", "lockstep", "--dds", vendor,
                           "--log-level", "info", "--set", "control.failsafe.lockstep_input_timeout_ms=1500",
                           *extra, timeout=300)
        self.assertEqual(res.returncode, 0, f"{name} run failed:\n{res.stdout}\n{res.stderr}")
        print(f"{vendor} {name} run: {time.monotonic() - started:.1f} s wall")
        # Each process really ran on the vendor claimed.
        for p in t.load_json(out / "processes.json"):
            self.assertEqual(p["vendor"], vendor, p)
            self.assertIn(t.VENDOR_LIBRARY[vendor], p["dds_library"] or "", p)
        return out

    def log(self, out: Path, service: str) -> str:
        return (out / "logs" / f"{service}.log").read_text()

    def failsafe_events(self, out: Path) -> list[str]:
        return [line for name in t.SERVICES for line in self.log(out, name).splitlines() if "failsafe at" in line]

    def counters(self, out: Path, service: str) -> tuple[int, int]:
        """(samples in, samples rejected) from the service's last words."""
        m = re.search(r"stopped: (\d+) samples in, \d+ out, (\d+) rejected", self.log(out, service))
        self.assertIsNotNone(m, f"{service}: no 'stopped' line in its log {out}: ...{self.log(out, service)[-600:]}")
        return int(m[1]), int(m[2])

    def service(self, program: str, vendor: str, name: str, *extra: str) -> subprocess.CompletedProcess:
        return t.run([str(t.BIN / program), "--dds", vendor, "--name", name, "--secure", str(self.ks),
                      "--peer-timeout-s", "5", *extra], timeout=120)

    # ------------------------------------------------------------------ the cases

    def check_vendor(self, vendor: str):
        control = Intruder(vendor, "listener", "--listen-only")
        insecure = self.fly(vendor, "insecure")
        listened = control.stop()
        self.assertGreater(listened["heartbeat_writers"], 0, f"control intruder saw nobody: {listened}")
        self.assertGreater(listened["heartbeats"], 0, listened)
        self.assertFalse(listened["security_active"])

        secure = self.fly(vendor, "secure", "--secure", str(self.ks))
        t.assert_same_trajectory(self, insecure / "trajectory.csv", secure / "trajectory.csv",
                                 f"secure differs from insecure (failsafe events: "
                                 f"{self.failsafe_events(insecure) + self.failsafe_events(secure)})")
        for name in t.SERVICES:
            self.assertIn("DDS Security active", self.log(secure, name), name)
            self.assertNotIn("DDS Security active", self.log(insecure, name), name)

        intruders = {
            "no-certificate": Intruder(vendor, "intruder"),
            "other-ca": Intruder(vendor, "agent-1", "--enclave", str(self.rogue / "enclaves" / "agent-1")),
            "not-permitted": Intruder(vendor, "intruder", "--enclave", str(self.ks / "enclaves" / "intruder")),
        }
        attacked = self.fly(vendor, "attacked", "--secure", str(self.ks))
        reports = {kind: i.stop() for kind, i in intruders.items()}
        print(f"\n{vendor} intruders: {json.dumps(reports, indent=1)}")
        self.assertEqual((secure / "trajectory.csv").read_bytes(), (attacked / "trajectory.csv").read_bytes(),
                         "the intruders changed the trajectory")

        nocert, other, narrow = reports["no-certificate"], reports["other-ca"], reports["not-permitted"]
        for kind, report in (("no-certificate", nocert), ("other-ca", other)):
            self.assertEqual(report["participant"], "ok", kind)
            for topic in ATTACKED:
                self.assertEqual(report["writers"][topic], "created", f"{kind} {topic}")
                self.assertEqual(report["max_matched_readers"][topic], 0, f"{kind}: a service took {topic}")
            self.assertGreater(report["written"], 100, f"{kind} wrote too little to be a test")
            self.assertEqual(report["heartbeat_writers"], 0, f"{kind} discovered the services")
        self.assertFalse(nocert["security_active"])
        self.assertTrue(other["security_active"])
        # Admitted (it sees the heartbeats it may read) but not allowed to write anything.
        self.assertEqual(narrow["participant"], "ok")
        self.assertTrue(narrow["security_active"])
        self.assertGreater(narrow["heartbeat_writers"], 0, narrow)
        for topic in ATTACKED:
            self.assertTrue(narrow["writers"][topic].startswith("refused:"), f"not-permitted {topic}: {narrow}")
        self.assertEqual(narrow["written"], 0)

        # The services took nothing more than without intruders, and rejected nothing.
        for name in t.SERVICES:
            taken, rejected = self.counters(attacked, name)
            self.assertEqual(rejected, 0, name)
            if name != "plant":  # the plant also counts heartbeats, which depend on wall time
                self.assertEqual(taken, self.counters(secure, name)[0], f"{name} took extra samples")
        # The participant from another CA left a trace in the services' logs: the backend's
        # line on Fast DDS, Cyclone's own handshake error (naming the impostor) on Cyclone.
        trace = (re.compile(r"DDS Security rejected remote participant") if vendor == "fastdds" else
                 re.compile(r"handshake .*failed: Certificate not valid.*CN=agent-1"))
        rejections = [n for n in t.SERVICES if trace.search(self.log(attacked, n))]
        self.assertTrue(rejections, "no service logged the rejected participant")
        print(f"{vendor}: services that logged the rejection: {', '.join(rejections)}")

    def check_own_slice_only(self, vendor: str):
        # Each agent is granted only its own UAV's allocation topic: agent-1's identity of the
        # keystore made from deploy/compose.yaml may read tandem/allocation/uav1, and the
        # vendor's access control refuses it a reader on agent-2's tandem/allocation/uav2.
        res = t.run([str(INTRUDER), "--dds", vendor, "--name", "agent-1", "--duration-s", "0.5", "--listen-only",
                     "--enclave", str(self.ks / "enclaves" / "agent-1"),
                     "--read", "tandem/allocation/uav1", "--read", "tandem/allocation/uav2"], timeout=120)
        self.assertEqual(res.returncode, 0, res.stderr)
        report = json.loads(res.stdout.strip().splitlines()[-1])
        print(f"{vendor} agent-1 readers: {report['readers']}")
        mapped = " ".join(report["dds_libraries_mapped"])
        other = "cyclonedds" if vendor == "fastdds" else "fastdds"
        self.assertIn(t.VENDOR_LIBRARY[vendor], mapped, report)
        self.assertNotIn(t.VENDOR_LIBRARY[other], mapped, report)
        self.assertEqual(report["participant"], "ok", report)
        self.assertTrue(report["security_active"], report)
        self.assertEqual(report["readers"]["tandem/allocation/uav1"], "created", report)
        self.assertTrue(report["readers"]["tandem/allocation/uav2"].startswith("refused:"), report)

    def check_refusals(self, vendor: str):
        # Refused by the vendor's plugins themselves ("DDS Security refused"); the service names
        # the keystore check, and the check says why.
        for name, why in (("expired-cert", "expired on 2021-01-01"), ("expired-grant", "ended on 2021-01-01")):
            res = self.service("tandem-allocator", vendor, name)
            self.assertEqual(res.returncode, 2, res.stderr)
            self.assertIn(f"DDS Security refused the {vendor} participant '{name}'", res.stderr)
            enclave = str(Path(self.ks) / "enclaves" / name)
            self.assertIn(f"'tandem keystore check {enclave}' says what is wrong", res.stderr)
            check = t.run([str(t.SOURCE / "tools" / "tandem"), "keystore", "check", enclave], timeout=60)
            self.assertEqual(check.returncode, 1, check.stdout + check.stderr)
            self.assertIn(why, check.stdout)
        res = self.service("tandem-admittance", vendor, "narrow", "--scenario", str(self.scenario))
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("tandem/reference", res.stderr)
        self.assertIn("permissions.xml", res.stderr)
        res = self.service("tandem-allocator", vendor, "nobody")
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("tandem keystore add-service", res.stderr)

    def test_fastdds(self):
        self.check_vendor("fastdds")
        self.check_refusals("fastdds")
        self.check_own_slice_only("fastdds")

    def test_cyclonedds(self):
        self.check_vendor("cyclonedds")
        self.check_refusals("cyclonedds")
        self.check_own_slice_only("cyclonedds")

    def test_mixed_vendors_refused(self):
        res = t.tandem_run(self.scenario, self.root / "mixed", "--secure", str(self.ks), "--dds", "cyclonedds",
                           "--dds-of", "agent-2=fastdds")
        self.assertEqual(res.returncode, 2, res.stdout + res.stderr)
        self.assertIn("mixed DDS vendors is refused", res.stderr)


if __name__ == "__main__":
    t.main()
