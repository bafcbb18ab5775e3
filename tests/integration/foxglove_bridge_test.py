"""The Foxglove WebSocket bridge (`tandem monitor foxglove`, docs/monitoring.md) during a
realtime flight, tested with independent clients from npm (@foxglove/ws-protocol over `ws`,
schemas parsed and messages decoded by @foxglove/omgidl-*; tests/js/foxglove_client.cjs): the
bridge on Fast DDS and on Cyclone DDS (each process checked for the vendor library it mapped)
watching a Cyclone DDS system; serverInfo with the `time` capability; every Tandem topic
advertised with its omgidl schema; two clients at once, each receiving nearly every
tandem/state sample published while it is subscribed, decoded; one of them sends text that is
not JSON and subscribes to a channel that does not exist, gets the protocol's error status for
each, and both go on receiving. The derived channels for the 3D panel, /scene
(foxglove.SceneUpdate) and /tf (foxglove.FrameTransforms), JSON at 20 Hz with the beam, both
UAVs in their frames, the force and the reference path; every topic the layout of
deploy/foxglove shows is advertised. A bad --listen is a clear error."""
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

    def client(self, url, mode, topic="tandem/state"):
        node = shutil.which("node")
        modules = t.BUILD / "js" / "node_modules"
        self.assertIsNotNone(node, "node is not installed (tools/install-deps.sh installs it)")
        self.assertTrue((modules / "@foxglove" / "ws-protocol").is_dir(),
                        f"{modules}: no @foxglove/ws-protocol (tools/test.sh installs tests/js/package.json there)")
        return subprocess.Popen([node, str(t.SOURCE / "tests" / "js" / "foxglove_client.cjs"), url, topic,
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
        self.assertIn("clientPublish", seen["server_info"]["capabilities"], name)
        self.assertGreater(seen["time_frames"], 0, name)
        for topic in TOPICS + ["/scene", "/tf"]:
            self.assertIn(topic, seen["topics"], name)
        self.assertEqual((seen["schema_name"], seen["schema_encoding"], seen["encoding"]),
                         ("tandem::PlantState", "omgidl", "cdr"), name)
        # Nearly every state the plant published while subscribed (realtime topics are best
        # effort): the decoded steps span the window, and 90 % of them came.
        span = int(seen["last"]["step"]) - int(seen["first"]["step"]) + 1
        self.assertGreater(span, 100, name)
        self.assertGreaterEqual(seen["count"], 0.9 * span, f"{name}: {seen['count']} of {span} steps")
        self.assertGreater(seen["count_after_bad_input"], 0, f"{name}: nothing after the bad requests")

    def check_scene(self, seen, name, during_takeoff):
        """/scene: foxglove.SceneUpdate as JSON at 20 Hz, the beam, both UAVs, the force, the
        reference point, and its path since the bridge started: a line while it climbed, none
        while it holds (one point)."""
        self.assertEqual((seen["schema_name"], seen["schema_encoding"], seen["encoding"]),
                         ("foxglove.SceneUpdate", "jsonschema", "json"), name)
        self.assertGreaterEqual(seen["count"], 0.7 * 20 * SECONDS, f"{name}: {seen['count']} scene updates")
        update = seen["last"]["sample"]
        self.assertEqual([e["id"] for e in update["entities"]], ["beam", "uav1", "uav2", "human_force", "reference"], name)
        frames = {e["id"]: e["frame_id"] for e in update["entities"]}
        self.assertEqual(frames, {"beam": "payload", "uav1": "uav1", "uav2": "uav2", "human_force": "world",
                                  "reference": "world"}, name)
        reference = next(e for e in update["entities"] if e["id"] == "reference")
        self.assertEqual(len(reference["spheres"]), 1, f"{name}: no current reference point")
        self.assertGreater(reference["spheres"][0]["pose"]["position"]["z"], 0.1, name)
        if during_takeoff:
            self.assertEqual(len(reference["lines"]), 1, f"{name}: no path of the climb")
            points = reference["lines"][0]["points"]
            self.assertGreaterEqual(len(points), 2, name)
            self.assertGreater(points[-1]["z"], points[0]["z"], f"{name}: the path does not climb")
        else:
            self.assertEqual(reference["lines"], [], f"{name}: a path while the reference holds")

    def check_transforms(self, seen, name):
        self.assertEqual((seen["schema_name"], seen["encoding"]), ("foxglove.FrameTransforms", "json"), name)
        self.assertGreaterEqual(seen["count"], 0.7 * 20 * SECONDS, f"{name}: {seen['count']} transforms")
        transforms = seen["last"]["sample"]["transforms"]
        self.assertEqual([(x["parent_frame_id"], x["child_frame_id"]) for x in transforms],
                         [("world", "payload"), ("payload", "uav1"), ("payload", "uav2")], name)
        self.assertGreater(transforms[0]["translation"]["z"], 0.1, f"{name}: the payload is flying")
        self.assertEqual(transforms[1]["translation"], {"x": 0.0, "y": 1.0, "z": 0.0}, name)

    def fly_with(self, bridge_vendor, during_takeoff):
        proc, url = self.start_bridge(bridge_vendor)
        bad, good = self.client(url, "bad"), self.client(url, "good")
        scene, transforms = self.client(url, "good", "/scene"), self.client(url, "good", "/tf")
        bad_seen, good_seen = self.received(bad), self.received(good)
        self.check_scene(self.received(scene), f"{bridge_vendor} /scene", during_takeoff)
        self.check_transforms(self.received(transforms), f"{bridge_vendor} /tf")
        # Every topic the Foxglove layout of deploy/ shows is advertised.
        layout = json.loads((t.SOURCE / "deploy" / "foxglove" / "tandem-layout.json").read_text())
        shown = {p["value"].split(".")[0] for k, c in layout["configById"].items() if k.startswith("Plot!")
                 for p in c["paths"]} | set(layout["configById"]["3D!tandem"]["topics"])
        self.assertTrue(shown <= set(good_seen["topics"]), f"not advertised: {sorted(shown - set(good_seen['topics']))}")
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
            time.sleep(2.0)   # past the take-off's first second (it climbs for 3 s)
            self.fly_with("fastdds", during_takeoff=True)
            self.fly_with("cyclonedds", during_takeoff=False)

    def test_bad_listen_address(self):
        res = t.run([str(t.BIN / "tandem"), "monitor", "foxglove", "--listen", "not-an-address", "--port", "0"])
        self.assertEqual(res.returncode, 1, res.stderr)
        self.assertIn("--listen 'not-an-address': not an IP address", res.stderr)


if __name__ == "__main__":
    t.main()
