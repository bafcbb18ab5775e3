"""The Foxglove WebSocket bridge (`tandem monitor foxglove`, docs/monitoring.md) during a
realtime flight, tested with independent clients from npm (@foxglove/ws-protocol over `ws`,
schemas parsed and messages decoded by @foxglove/omgidl-*; tests/js/foxglove_client.cjs): the
bridge on Fast DDS and on Cyclone DDS (each process checked for the vendor library it mapped)
watching a Cyclone DDS system; serverInfo with the `time` capability; every Tandem topic
advertised with its omgidl schema; two clients at once, each receiving nearly every
tandem/state sample published while it is subscribed, decoded; one of them sends text that is
not JSON and subscribes to a channel that does not exist, gets the protocol's error status for
each, and both go on receiving. A bad --listen is a clear error."""
import json
import os
import shutil
import subprocess
import time
import unittest
from pathlib import Path

import tandem_testlib as t
from monitor_test import system

TOPICS = ["tandem/state", "tandem/ft_raw", "tandem/human_wrench", "tandem/reference", "tandem/setpoint",
          "tandem/wrench_cmd", "tandem/allocation/uav1", "tandem/allocation/uav2", "tandem/rotor_cmd",
          "tandem/heartbeat"]
SECONDS = 4


class Bridge(unittest.TestCase):
    def start_bridge(self, vendor):
        proc = subprocess.Popen([str(t.BIN / "tandem"), "monitor", "--dds", vendor, "foxglove", "--port", "0"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        def stop():
            if proc.poll() is None:
                proc.terminate()
            proc.communicate(timeout=30)   # and close its pipes
        self.addCleanup(stop)
        line = proc.stdout.readline()
        self.assertIn("listening on ws://127.0.0.1:", line, proc.stderr.read() if proc.poll() is not None else line)
        url = line.split("listening on ")[1].split()[0]
        maps = Path(f"/proc/{proc.pid}/maps").read_text()
        self.assertIn(t.VENDOR_LIBRARY[vendor], maps, f"the bridge did not map {vendor}'s library")
        return proc, url

    def client(self, url, mode):
        node = shutil.which("node")
        modules = t.BUILD / "js" / "node_modules"
        self.assertIsNotNone(node, "node is not installed (tools/install-deps.sh installs it)")
        self.assertTrue((modules / "@foxglove" / "ws-protocol").is_dir(),
                        f"{modules}: no @foxglove/ws-protocol (tools/test.sh installs tests/js/package.json there)")
        return subprocess.Popen([node, str(t.SOURCE / "tests" / "js" / "foxglove_client.cjs"), url, "tandem/state",
                                 str(SECONDS), mode], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "NODE_PATH": str(modules)})

    def received(self, proc):
        out, err = proc.communicate(timeout=60)
        self.assertTrue(out.strip(), err)
        seen = json.loads(out.strip().splitlines()[-1])
        self.assertNotIn("error", seen, seen.get("error"))
        self.assertEqual(proc.returncode, 0, err)
        return seen

    def check_served(self, seen, name):
        self.assertEqual(seen["server_info"]["name"], "tandem", name)
        self.assertIn("time", seen["server_info"]["capabilities"], name)
        self.assertGreater(seen["time_frames"], 0, name)
        for topic in TOPICS:
            self.assertIn(topic, seen["topics"], name)
        self.assertEqual((seen["schema_name"], seen["schema_encoding"], seen["encoding"]),
                         ("tandem::PlantState", "omgidl", "cdr"), name)
        # Nearly every state the plant published while subscribed (realtime topics are best
        # effort): the decoded steps span the window, and 90 % of them came.
        span = int(seen["last"]["step"]) - int(seen["first"]["step"]) + 1
        self.assertGreater(span, 100, name)
        self.assertGreaterEqual(seen["count"], 0.9 * span, f"{name}: {seen['count']} of {span} steps")
        self.assertGreater(seen["count_after_bad_input"], 0, f"{name}: nothing after the bad requests")

    def fly_with(self, bridge_vendor):
        proc, url = self.start_bridge(bridge_vendor)
        bad, good = self.client(url, "bad"), self.client(url, "good")
        bad_seen, good_seen = self.received(bad), self.received(good)
        self.check_served(bad_seen, f"{bridge_vendor} client with bad requests")
        self.check_served(good_seen, f"{bridge_vendor} client alongside")
        errors = [s["message"] for s in bad_seen["statuses"] if s["level"] == 2]
        self.assertTrue(any("not a JSON object" in m for m in errors), errors)
        self.assertTrue(any("channel 987654 is not advertised" in m for m in errors), errors)
        self.assertEqual([s for s in good_seen["statuses"] if s["level"] == 2], [])
        self.assertIsNone(proc.poll(), "the bridge exited")
        print(f"bridge on {bridge_vendor}: {bad_seen['count']} and {good_seen['count']} states in {SECONDS} s")

    def test_bridge_on_both_vendors_during_a_realtime_flight(self):
        with system("cyclonedds", {}, mode="realtime"):
            time.sleep(2.0)   # past the take-off's first second
            self.fly_with("fastdds")
            self.fly_with("cyclonedds")

    def test_bad_listen_address(self):
        res = t.run([str(t.BIN / "tandem"), "monitor", "foxglove", "--listen", "not-an-address", "--port", "0"])
        self.assertEqual(res.returncode, 1, res.stderr)
        self.assertIn("--listen 'not-an-address': not an IP address", res.stderr)


if __name__ == "__main__":
    t.main()
