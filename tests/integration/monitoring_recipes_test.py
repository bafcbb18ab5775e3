"""The DDS-tool recipes of docs/monitoring.md, run as written there: Cyclone's ddsperf on
Tandem's domain and loopback profile is seen by `tandem monitor`; tshark decodes Tandem's RTPS
traffic on lo with the topic names visible (from both vendors); `--fast-statistics` switches
Fast DDS's statistics topics on (and they are off without it)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

import tandem_testlib as t

DOMAIN = int(os.environ.get("TANDEM_DOMAIN_ID", "0"))
CYCLONE_PROFILE = t.SOURCE / "deploy" / "cyclone" / "localhost.xml"
SHORT = """
name: recipe-short
duration_s: 1.0
takeoff: {altitude_m: 1.5, duration_s: 0.5}
forces: []
"""
TANDEM_TOPICS = {"tandem/state", "tandem/rotor_cmd", "tandem/allocation/uav1", "tandem/allocation/uav2", "tandem/wrench_cmd", "tandem/setpoint",
                 "tandem/reference", "tandem/human_wrench", "tandem/ft_raw", "tandem/heartbeat", "tandem/status"}
# The tshark run below: plant and allocator on Cyclone DDS, the rest on Fast DDS. The topics
# each vendor's participants announce (RTPS vendor ids as tshark prints rtps.vendorId).
VENDOR_TOPICS = {
    "0x0110": {"tandem/state", "tandem/ft_raw", "tandem/rotor_cmd", "tandem/wrench_cmd", "tandem/allocation/uav1", "tandem/allocation/uav2",
               "tandem/reference", "tandem/setpoint", "tandem/heartbeat"},
    "0x010f": {"tandem/state", "tandem/ft_raw", "tandem/human_wrench", "tandem/reference", "tandem/setpoint",
               "tandem/wrench_cmd", "tandem/allocation/uav1", "tandem/allocation/uav2", "tandem/rotor_cmd", "tandem/heartbeat"},
}


def monitor_list(vendor: str, wait_s: float = 2.0) -> dict:
    res = t.run([str(t.BIN / "tandem"), "monitor", "--dds", vendor, "--json", "list", "--wait-s", str(wait_s)],
                timeout=60)
    if res.returncode != 0:
        raise AssertionError(f"monitor list failed: {res.stderr}")
    return json.loads(res.stdout)


def capture_priority():
    """In the capture's child before exec: SCHED_FIFO one above the runner (51), if allowed."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(52))
    except OSError:
        pass   # no CAP_SYS_NICE: normal priority, the 64 MiB buffer alone


def stop(proc: subprocess.Popen):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class Recipes(unittest.TestCase):
    def test_ddsperf_on_tandems_domain_is_seen_by_the_monitor(self):
        # docs/monitoring.md, "ddsperf": the project's loopback profile, Tandem's domain.
        env = dict(os.environ, CYCLONEDDS_URI=f"file://{CYCLONE_PROFILE}")
        # Its output to a file: a pipe nobody reads would fill up and stall ddsperf's threads.
        log = tempfile.TemporaryFile(mode="w+")
        perf = subprocess.Popen(["ddsperf", "-i", str(DOMAIN), "-D", "60", "pub", "50Hz"], env=env,
                                stdout=log, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 30
            while True:
                listing = monitor_list("fastdds")   # the other vendor, on purpose
                foreign = [p for p in listing["participants"] if not p["tandem"]]
                topics = {x["name"]: x for x in listing["topics"]}
                perf_topics = [name for name in topics if name.startswith("DDSPerf")]
                if (foreign and "DDSPerfRDataKS" in topics) or time.monotonic() > deadline:
                    break
            log.seek(0)
            self.assertIsNone(perf.poll(), f"ddsperf exited: {log.read()}")
            self.assertEqual(len(foreign), 1, listing["participants"])
            self.assertEqual(foreign[0]["vendor_id"], "0x0110")
            self.assertEqual(foreign[0]["vendor"], "Eclipse Cyclone DDS")
            self.assertIsNone(foreign[0]["pid"], "ddsperf does not announce Tandem's user data")
            # `pub` writes DDSPerfRDataKS (type KeyedSeq, the default -T KS).
            self.assertIn("DDSPerfRDataKS", topics, sorted(topics))
            self.assertEqual(topics["DDSPerfRDataKS"]["types"], ["KeyedSeq"])
            self.assertEqual([w["participant_guid"] for w in topics["DDSPerfRDataKS"]["writers"]], [foreign[0]["guid"]])
            # Its type is not a Tandem message: echo says so instead of guessing.
            res = t.run([str(t.BIN / "tandem"), "monitor", "--dds", "fastdds", "echo", "DDSPerfRDataKS", "--timeout-s", "20"],
                        timeout=60)
            self.assertEqual(res.returncode, 1)
            self.assertIn("has type KeyedSeq, which is not a Tandem message type", res.stderr)
        finally:
            stop(perf)
            log.close()

    def test_tshark_decodes_tandem_topic_names_on_loopback(self):
        tshark = shutil.which("tshark")
        self.assertIsNotNone(tshark, "tshark is not installed: tools/install-deps.sh --with net")
        # docs/monitoring.md, "tshark": this domain's RTPS ports only (7400 + 250 * domain ...).
        base = 7400 + 250 * DOMAIN
        with t.tempdir() as tmp:
            root = Path(tmp)
            capture = root / "rtps.pcapng"
            # The chain's services run SCHED_FIFO 50 and keep both cores busy in lockstep: a
            # capture at normal priority is starved and the kernel drops what its 2 MiB buffer
            # cannot hold (frames the senders never resend, since they were delivered). So the
            # capture runs above the chain where the system allows it, with a 64 MiB buffer.
            # Its messages to a file: read while it runs and after it stopped, never blocking.
            cap_log = root / "tshark.log"
            with open(cap_log, "w") as log:
                cap = subprocess.Popen([tshark, "-q", "-B", "64", "-i", "lo", "-f", f"udp portrange {base}-{base + 249}",
                                        "-w", str(capture)],
                                       stdout=subprocess.DEVNULL, stderr=log, preexec_fn=capture_priority)
            try:
                # tshark says when it captures; only then start the system.
                deadline = time.monotonic() + 30
                while "Capturing on" not in cap_log.read_text() and time.monotonic() < deadline and cap.poll() is None:
                    time.sleep(0.05)
                self.assertIn("Capturing on", cap_log.read_text())
                scenario = t.write_scenario(root, SHORT)
                res = t.tandem_run(scenario, root / "out", "--mode", "lockstep", "--dds", "fastdds",
                                   "--dds-of", "plant=cyclonedds", "--dds-of", "allocator=cyclonedds", "--quiet",
                                   timeout=180)
                self.assertEqual(res.returncode, 0, f"{res.stdout}\n{res.stderr}")
            finally:
                stop(cap)
            capture_report = " ".join(cap_log.read_text().split())   # "N packets captured", drops if any
            decoded = t.run([tshark, "-r", str(capture), "-Y", "rtps.param.topicName", "-T", "fields",
                             "-e", "rtps.vendorId", "-e", "rtps.param.topicName"], timeout=120)
            self.assertEqual(decoded.returncode, 0, decoded.stderr)
        # One line per frame: the vendor id of each RTPS message in it, then every topic name.
        by_vendor: dict[str, set[str]] = {}
        for line in decoded.stdout.splitlines():
            vendors, _, names = line.partition("\t")
            senders = set(vendors.split(","))
            if len(senders) == 1:
                by_vendor.setdefault(senders.pop(), set()).update(n for n in names.split(",") if n)
        seen = set().union(*by_vendor.values()) if by_vendor else set()
        self.assertTrue(TANDEM_TOPICS <= seen,
                        f"missing {sorted(TANDEM_TOPICS - seen)}; tshark saw {by_vendor}; capture: {capture_report}")
        for vendor_id, expected in VENDOR_TOPICS.items():
            got = by_vendor.get(vendor_id, set())
            self.assertTrue(expected <= got,
                            f"{vendor_id}: missing {sorted(expected - got)}; tshark saw {by_vendor}; capture: {capture_report}")

    def test_fast_statistics_option_switches_the_statistics_topics_on(self):
        # Two force bridges (they start alone and wait for their peers): one with the option,
        # one without; each one's statistics writers are told apart by its participant GUID.
        def bridge(*flags: str) -> subprocess.Popen:
            return subprocess.Popen([str(t.BIN / "tandem-force-bridge"), "--dds", "fastdds", "--peer-timeout-s", "60",
                                     "--name", "bridge-" + ("on" if flags else "off"), *flags],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

        on, off = bridge("--fast-statistics"), bridge()
        try:
            deadline = time.monotonic() + 30
            while True:
                # A Fast DDS monitor: Cyclone 0.10 drops the SEDP announcements of these
                # writers (docs/monitoring.md).
                listing = monitor_list("fastdds")
                by_pid = {p["pid"]: p for p in listing["participants"] if p["tandem"]}
                if {on.pid, off.pid} <= set(by_pid) or time.monotonic() > deadline:
                    break
            self.assertIn(on.pid, by_pid, "the bridge with --fast-statistics was not discovered")
            self.assertIn(off.pid, by_pid, "the bridge without it was not discovered")

            def statistics_topics(pid: int) -> set[str]:
                guid = by_pid[pid]["guid"]
                return {x["name"] for x in listing["topics"] if x["name"].startswith("_fastdds_statistics_")
                        and any(w["participant_guid"] == guid for w in x["writers"])}

            # A few of the topics of fastdds/statistics/topic_names.hpp.
            for topic in ("_fastdds_statistics_history2history_latency", "_fastdds_statistics_publication_throughput",
                          "_fastdds_statistics_rtps_sent", "_fastdds_statistics_physical_data"):
                self.assertIn(topic, statistics_topics(on.pid), sorted(x["name"] for x in listing["topics"]))
            self.assertEqual(statistics_topics(off.pid), set(), "no statistics topics without the option")
        finally:
            stop(on)
            stop(off)


if __name__ == "__main__":
    t.main()
