"""`tandem monitor` on a running system (docs/monitoring.md): `list` shows all 8 services,
every topic with its type and writers, and the right vendor per participant on Fast DDS, on
Cyclone DDS and on a mixed system, each seen from a monitor of the other vendor; `hz` on the
state topic reports the configured rate in realtime; `echo` decodes known fields."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import time
import unittest
from contextlib import contextmanager
from pathlib import Path

import yaml

import tandem_testlib as t

# Long enough never to end while a test looks at it: `down` stops it.
SCENARIO = """
name: monitor-hover
duration_s: 600.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces: []
"""

TOPIC_TYPES = {
    "tandem/ft_raw": "tandem::FtRaw",
    "tandem/human_wrench": "tandem::HumanWrench",
    "tandem/reference": "tandem::Reference",
    "tandem/setpoint": "tandem::AttitudeSetpoint",
    "tandem/wrench_cmd": "tandem::WrenchCmd",
    "tandem/allocation/uav1": "tandem::Allocation",
    "tandem/allocation/uav2": "tandem::Allocation",
    "tandem/rotor_cmd": "tandem::RotorCmd",
    "tandem/state": "tandem::PlantState",
    "tandem/heartbeat": "tandem::Heartbeat",
    "tandem/status": "tandem::FailsafeStatus",
    "tandem/position_ctrl_state": "tandem::PositionCtrlState",
}
# Who writes what (docs/topics.md).
WRITERS = {
    "tandem/ft_raw": {"plant"},
    "tandem/human_wrench": {"force-bridge"},
    "tandem/reference": {"admittance"},
    "tandem/setpoint": {"position-ctrl"},
    "tandem/wrench_cmd": {"attitude-ctrl"},
    "tandem/allocation/uav1": {"allocator"},
    "tandem/allocation/uav2": {"allocator"},
    "tandem/rotor_cmd": {"agent-1", "agent-2"},
    "tandem/state": {"plant"},
    "tandem/heartbeat": set(t.SERVICES),
    "tandem/status": set(t.SERVICES),
    # The plant keeps the newest state of each service and republishes it, so that a restarted
    # service finds it after its predecessor's writer is gone (docs/failsafe.md).
    "tandem/position_ctrl_state": {"position-ctrl", "plant"},
    # The admittance's state is its last reference: only the plant writes the kept copy.
    "tandem/admittance_state": {"plant"},
    "tandem/bridge_state": {"force-bridge", "plant"},
}
VENDOR_ID = {"fastdds": "0x010f", "cyclonedds": "0x0110"}
MIXED = {"position-ctrl": "cyclonedds", "allocator": "cyclonedds", "plant": "cyclonedds"}


def configured_rate_hz() -> float:
    params = yaml.safe_load((t.SOURCE / "config" / "default.yaml").read_text())
    return float(params["control"]["rate_hz"])


@contextmanager
def system(vendor: str, overrides: dict[str, str], mode: str = "realtime"):
    """`tandem up` with `vendor` for every service but `overrides`; `tandem down` at the end."""
    with t.tempdir() as tmp:
        root = Path(tmp)
        scenario = t.write_scenario(root, SCENARIO)
        cmd = [str(t.BIN / "tandem"), "up", "--scenario", str(scenario), "--out", str(root / "out"),
               "--mode", mode, "--dds", vendor]
        for service, v in overrides.items():
            cmd += ["--dds-of", f"{service}={v}"]
        res = t.run(cmd, timeout=120)
        try:
            if res.returncode != 0:
                raise AssertionError(f"tandem up failed:\n{res.stdout}\n{res.stderr}")
            yield root / "out"
        finally:
            down = t.run([str(t.BIN / "tandem"), "down"], timeout=60)
            if down.returncode != 0:
                print(f"tandem down: {down.stdout}\n{down.stderr}")


def monitor(*args: str, vendor: str, timeout: float = 60) -> tuple[subprocess.CompletedProcess, str]:
    """Runs `tandem monitor --dds VENDOR ARGS`; returns the result and the DDS library the
    monitor process really mapped (read from /proc while it runs)."""
    cmd = [str(t.BIN / "tandem"), "monitor", "--dds", vendor, *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    mapped = ""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and not mapped and time.monotonic() < deadline:
        try:
            maps = Path(f"/proc/{proc.pid}/maps").read_text()
        except OSError:
            break
        mapped = " ".join(sorted({lib for lib in t.VENDOR_LIBRARY.values() if lib in maps}))
        time.sleep(0.05)
    try:
        out, err = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"{' '.join(cmd)} did not finish in {timeout} s:\n{out}\n{err}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err), mapped


def services_of(listing: dict) -> dict[str, dict]:
    return {p["service"]: p for p in listing["participants"] if p["tandem"]}


class Monitor(unittest.TestCase):
    def list_until_complete(self, vendor: str) -> dict:
        """`monitor list --json` until every service and every topic's writers are seen (the
        system may still be starting); the last listing either way."""
        deadline = time.monotonic() + 60
        while True:
            res, mapped = monitor("--json", "list", "--wait-s", "2", vendor=vendor)
            self.assertEqual(res.returncode, 0, res.stderr)
            self.assertEqual(mapped, t.VENDOR_LIBRARY[vendor], "the monitor must run on the vendor it was given")
            listing = json.loads(res.stdout)
            writers = {x["name"]: {w["participant"] for w in x["writers"]} for x in listing["topics"]}
            complete = set(services_of(listing)) >= set(t.SERVICES) and all(
                writers.get(topic, set()) >= who for topic, who in WRITERS.items())
            if complete or time.monotonic() > deadline:
                return listing
            time.sleep(0.5)

    def check_listing(self, listing: dict, out: Path, vendors: dict[str, str], monitor_vendor: str):
        self.assertEqual(listing["monitor_vendor"], monitor_vendor)
        self.assertEqual(listing["domain"], int(os.environ.get("TANDEM_DOMAIN_ID", "0")))
        seen = services_of(listing)
        self.assertEqual(sorted(seen), sorted(t.SERVICES), "every service, once")
        # What the processes really loaded, from the runner's /proc reading.
        processes = {p["name"]: p for p in t.load_json(out / "processes.json")}
        for service, p in seen.items():
            vendor = vendors[service]
            self.assertEqual(p["vendor_id"], VENDOR_ID[vendor], f"{service}: RTPS vendor id")
            self.assertEqual(p["tandem_vendor"], vendor, service)
            self.assertEqual(p["pid"], processes[service]["pid"], f"{service}: process id")
            self.assertIn(t.VENDOR_LIBRARY[vendor], processes[service]["dds_library"], service)
            self.assertEqual(p["host"], socket.gethostname())
        topics = {x["name"]: x for x in listing["topics"]}
        for topic, type_name in TOPIC_TYPES.items():
            self.assertIn(topic, topics, f"topic {topic} not listed")
            self.assertEqual(topics[topic]["types"], [type_name], topic)
            self.assertEqual({w["participant"] for w in topics[topic]["writers"]}, WRITERS[topic], topic)
        # The readers of the state topic: everyone who steps on it (docs/architecture.md).
        state_readers = {r["participant"] for r in topics["tandem/state"]["readers"]}
        self.assertTrue({"force-bridge", "position-ctrl", "attitude-ctrl", "agent-1", "agent-2"} <= state_readers,
                        state_readers)
        # Each UAV's slice of the allocation has one reader: that UAV's agent.
        for uav in (1, 2):
            slice_readers = {r["participant"] for r in topics[f"tandem/allocation/uav{uav}"]["readers"]}
            self.assertEqual(slice_readers, {f"agent-{uav}"}, f"tandem/allocation/uav{uav}")
        self.assertNotIn("tandem/allocation", topics, "the allocation is one topic per UAV")

    def wait_for_processes_json(self, out: Path):
        deadline = time.monotonic() + 30
        while not (out / "processes.json").exists() and time.monotonic() < deadline:
            time.sleep(0.2)

    def test_fastdds_system_seen_from_cyclonedds(self):
        vendors = {s: "fastdds" for s in t.SERVICES}
        with system("fastdds", {}) as out:
            listing = self.list_until_complete("cyclonedds")
            self.wait_for_processes_json(out)
            self.check_listing(listing, out, vendors, "cyclonedds")

    def test_mixed_system_seen_from_both(self):
        vendors = {s: MIXED.get(s, "fastdds") for s in t.SERVICES}
        with system("fastdds", MIXED) as out:
            for monitor_vendor in ("cyclonedds", "fastdds"):
                listing = self.list_until_complete(monitor_vendor)
                self.wait_for_processes_json(out)
                self.check_listing(listing, out, vendors, monitor_vendor)

    def test_cyclonedds_system_list_hz_echo(self):
        vendors = {s: "cyclonedds" for s in t.SERVICES}
        with system("cyclonedds", {}) as out:
            listing = self.list_until_complete("fastdds")
            self.wait_for_processes_json(out)
            self.check_listing(listing, out, vendors, "fastdds")
            processes = {p["name"]: p for p in t.load_json(out / "processes.json")}

            # hz: the plant publishes one state per step at the control rate on the wall clock.
            # The rate it really stepped at is its own step counter over the same samples: on an
            # overloaded machine it falls behind the configured rate (and catches up after), and
            # the monitor must report what is there.
            rate = configured_rate_hz()
            res, _ = monitor("--json", "hz", "tandem/state", "--duration-s", "4", vendor="cyclonedds")
            self.assertEqual(res.returncode, 0, res.stderr)
            hz = json.loads(res.stdout)
            print(f"hz tandem/state: {hz['rate_hz']:.1f} Hz received, {hz['source_rate_hz']:.1f} Hz at the source, "
                  f"plant stepped at {hz['step_rate_hz']:.1f} Hz (configured {rate:.0f} Hz), "
                  f"jitter sd {hz['jitter_stddev_ms']:.3f} ms, max period {hz['period_max_ms']:.2f} ms, "
                  f"{hz['samples']} samples, lost {hz['lost']} (shared machine: noisy)")
            self.assertEqual(hz["type"], "tandem::PlantState")
            self.assertGreater(hz["samples"], 2 * rate, "about 4 s of samples")
            self.assertEqual(hz["lost"], 0, "loopback, best effort with a history of 64")
            self.assertEqual(hz["last_step"] - hz["first_step"] + 1, hz["samples"], "one sample per step, none twice")
            for key in ("rate_hz", "source_rate_hz"):
                self.assertAlmostEqual(hz[key], hz["step_rate_hz"], delta=0.05 * hz["step_rate_hz"], msg=key)
            # Realtime, not a lockstep run as fast as the machine goes (Cyclone: ~3200 steps/s).
            self.assertGreater(hz["step_rate_hz"], 0.5 * rate)
            self.assertLess(hz["step_rate_hz"], 2.0 * rate)
            self.assertGreaterEqual(hz["period_max_ms"], hz["period_mean_ms"])
            self.assertGreaterEqual(hz["period_mean_ms"], hz["period_min_ms"])

            # echo: the plant's heartbeat carries its pid and vendor.
            res, _ = monitor("echo", "tandem/heartbeat", "--format", "json", "--count", "100", vendor="fastdds")
            self.assertEqual(res.returncode, 0, res.stderr)
            beats = [json.loads(line) for line in res.stdout.splitlines()]
            self.assertEqual(len(beats), 100)
            plant = [b for b in beats if b["service"] == "plant"]
            self.assertTrue(plant, f"no heartbeat of the plant among {sorted({b['service'] for b in beats})}")
            self.assertEqual(plant[-1]["pid"], processes["plant"]["pid"])
            self.assertEqual(plant[-1]["vendor"], "cyclonedds")
            self.assertIn(plant[-1]["state"], (1, 2), "ready or running")
            self.assertGreater(plant[-1]["header"]["seq"], 0)

            # echo --format yaml: the state's time is its step times the control period.
            res, _ = monitor("echo", "tandem/state", "--format", "yaml", "--count", "3", vendor="cyclonedds")
            self.assertEqual(res.returncode, 0, res.stderr)
            states = [d for d in yaml.safe_load_all(res.stdout) if d]
            self.assertEqual(len(states), 3)
            for s in states:
                self.assertEqual(len(s["position_m"]), 3)
                self.assertGreater(s["header"]["step"], 0)
                self.assertAlmostEqual(s["time_s"], s["header"]["step"] / rate, delta=1e-9)
            self.assertGreater(states[-1]["header"]["step"], states[0]["header"]["step"])

            # One field, one line per sample.
            res, _ = monitor("echo", "tandem/state", "--field", "header.step", "--count", "2", vendor="cyclonedds")
            self.assertEqual(res.returncode, 0, res.stderr)
            lines = res.stdout.splitlines()
            self.assertEqual(len(lines), 2)
            self.assertRegex(lines[0], r"^header\.step=\d+$")

            # health --plain: a table with every service.
            res, _ = monitor("health", "--plain", "--duration-s", "3", vendor="cyclonedds")
            self.assertEqual(res.returncode, 0, res.stderr)
            for service in t.SERVICES:
                self.assertRegex(res.stdout, rf"(?m)^{service}\s+{processes[service]['pid']}\s+cyclonedds\s+(ready|running)")

            # latency: every hop of the chain is measured.
            res, _ = monitor("--json", "latency", "--duration-s", "2", vendor="cyclonedds")
            self.assertEqual(res.returncode, 0, res.stderr)
            hops = {h["name"]: h for h in json.loads(res.stdout)["hops"]}
            end_to_end = hops["end to end (state -> rotor_cmd)"]
            self.assertGreater(end_to_end["samples"], 100)
            self.assertGreater(end_to_end["p50_us"], 0.0)
            print(f"latency state -> rotor_cmd: p50 {end_to_end['p50_us']:.0f} us, p99 {end_to_end['p99_us']:.0f} us "
                  f"(shared machine: noisy)")

    def test_latency_in_lockstep(self):
        # Lockstep as well as realtime: the monitor's best-effort readers take what reaches them
        # of a chain that runs as fast as the machine goes, and every hop is joined by step.
        # With the chain (--mode lockstep: SCHED_FIFO 50 where allowed): below it, a monitor
        # receives what real-time throttling leaves over, once a single step in 2 s.
        with system("cyclonedds", {}, mode="lockstep"):
            res, _ = monitor("--json", "--mode", "lockstep", "latency", "--duration-s", "2", vendor="cyclonedds")
            self.assertEqual(res.returncode, 0, res.stderr)
            report = json.loads(res.stdout)
            self.assertRegex(report["monitor_scheduling"], r"^SCHED_FIFO priority 50,", res.stderr)
            hops = {h["name"]: h for h in report["hops"]}
            self.assertEqual(len(hops), 7)
            joined = {name: hop["samples"] for name, hop in hops.items()}
            delivered = {d["name"]: d["samples"] for d in report["delivery"]}
            for name, hop in hops.items():
                self.assertGreater(hop["samples"], 100, f"{name}: steps joined per hop {joined}, samples received "
                                                        f"per topic {delivered}")
                self.assertGreater(hop["p50_us"], 0.0, name)
            end_to_end = hops["end to end (state -> rotor_cmd)"]
            print(f"lockstep latency state -> rotor_cmd: {end_to_end['samples']} steps, p50 "
                  f"{end_to_end['p50_us']:.0f} us, p99 {end_to_end['p99_us']:.0f} us (shared machine: noisy)")

    def test_bad_input_is_named(self):
        res, _ = monitor("echo", "tandem/no_such_topic", "--timeout-s", "1", vendor="cyclonedds")
        self.assertEqual(res.returncode, 1)
        self.assertIn("tandem/no_such_topic", res.stderr)
        res = t.run([str(t.BIN / "tandem"), "monitor", "--dds", "opendds", "list"])
        self.assertEqual(res.returncode, 2)
        self.assertIn("opendds", res.stderr)
        res = t.run([str(t.BIN / "tandem"), "monitor", "--help"])
        self.assertEqual(res.returncode, 0)
        for sub in ("list", "hz", "echo", "latency", "health"):
            self.assertIn(sub, res.stdout)


if __name__ == "__main__":
    t.main()
