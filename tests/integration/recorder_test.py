"""The recorder, writing MCAP (the default of `--record`) and rosbag2's SQLite layout (.db3): a
lockstep run with `--record` captures every sample (count per topic = steps x
writers or instances, each step exactly once; the allocation as one topic per UAV, read back
together under tandem/allocation), `tandem record export` derives the plant's trajectory.csv
byte for byte and its flight figures from the recorded CDR samples, by the plant's own code
(tandem-record-derive), and `tandem record info` reports the counts. The MCAP file is also read by independent readers from npm (@mcap/core through its
indexes and as a stream with every CRC checked; the schemas parsed by @foxglove/omgidl-parser,
every message decoded by @foxglove/omgidl-serialization, tests/js/read_mcap.cjs): every
channel's count equals the run's own, and decoded fields equal the plant's trajectory.csv.
On Cyclone DDS. (A Fast DDS recorder of a Cyclone system is not tested here: under load
it falls seconds behind and loses what the writers still held when they exited, see
docs/recording.md, "Limits".)"""
import csv
import json
import os
import shutil
import sqlite3
import sys
from collections import Counter

import tandem_testlib as t

sys.path.insert(0, str(t.SOURCE / "tools"))
from tandem_cli import recording  # noqa: E402

SHORT_SCENARIO = """
name: test-record
duration_s: 2.5
takeoff: {altitude_m: 1.0, duration_s: 1.0}
forces:
  - {start_s: 1.5, duration_s: 0.5, force_n: [4.0, 0.0, 0.0]}
"""
UAVS = 2
# topic -> how many samples one step has (one writer per topic; keyed topics one per instance)
PER_STEP = {"tandem/state": 1, "tandem/ft_raw": UAVS, "tandem/human_wrench": 1,
            "tandem/reference": 1, "tandem/setpoint": 1, "tandem/wrench_cmd": 1,
            "tandem/allocation": UAVS, "tandem/rotor_cmd": UAVS}
KEY = {"tandem/ft_raw": "sensor_id", "tandem/allocation": "uav_id", "tandem/rotor_cmd": "uav_id"}


def read_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


class RecorderCapturesEverySample(t.AgainstTheSimulator):
    SCENARIO = SHORT_SCENARIO

    def fly_and_check(self, name, vendor_args, recorder_vendor, bag_name=None):
        """bag_name None: `--record` alone, which writes DIR/recording.mcap."""
        out = self.root / name
        bag = out / (bag_name or "recording.mcap")
        out.mkdir()
        record = ["--record"] + ([str(bag)] if bag_name else [])
        res = t.tandem_run(self.scenario, out, "--mode", "lockstep", *vendor_args, *record)
        self.assertEqual(res.returncode, 0, f"tandem run failed:\n{res.stdout}\n{res.stderr}")
        procs = {p["name"]: p for p in t.load_json(out / "processes.json")}
        self.assertIn("recorder", procs)
        self.assertEqual(procs["recorder"]["vendor"], recorder_vendor)
        self.assertIn(t.VENDOR_LIBRARY[recorder_vendor], procs["recorder"]["dds_library"] or "")
        self.assertEqual(procs["recorder"]["exit_code"], 0, procs["recorder"])

        # Recording does not change the flight: lockstep still equals the simulator.
        t.assert_same_trajectory(self, self.reference, out / "trajectory.csv")
        steps = t.load_json(out / "summary.json")["steps"]
        self.assertGreater(steps, 2000)
        rec = recording.Recording(str(bag))
        self.assertTrue(rec.complete, "the recorder did not close the recording")
        self.assertEqual(rec.tandem["vendor"], recorder_vendor)
        # Every sample of every step, exactly once.
        for topic, per_step in PER_STEP.items():
            names, rows = rec.table(topic)
            self.assertEqual(len(rows), steps * per_step, f"{topic}: {len(rows)} samples for {steps} steps")
            step = names.index("header.step")
            if topic in KEY:
                key = names.index(KEY[topic])
                seen = Counter((r[step], r[key]) for r in rows)
                expected = {(k, i) for k in range(steps) for i in range(1, UAVS + 1)}
            else:
                seen = Counter(r[step] for r in rows)
                expected = set(range(steps))
            self.assertEqual(set(seen), expected, f"{topic}: steps or instances missing")
            self.assertEqual(max(seen.values()), 1, f"{topic}: a step recorded twice")
            # receive time (the timestamp column) is not before the sample's own stamp
            stamp = names.index("header.stamp_ns")
            self.assertTrue(all(r[0] >= r[stamp] for r in rows), f"{topic}: received before it was stamped")
            self.assertTrue(all(r[1] > 0 for r in rows), f"{topic}: no source timestamp")
        # Heartbeats are time-based: every service's are there.
        names, rows = rec.table("tandem/heartbeat")
        services = {r[names.index("service")] for r in rows}
        self.assertTrue(set(t.SERVICES) <= services, services)

        if bag.suffix == ".db3":
            # The file is rosbag2's layout, readable by plain SQLite.
            db = sqlite3.connect(bag)
            self.assertEqual(db.execute("SELECT serialization_format FROM topics GROUP BY 1").fetchall(), [("cdr",)])
            total = db.execute("SELECT COUNT(*) FROM messages").fetchone()[0]
            db.close()
        else:
            total = self.check_mcap_independently(bag, rec, steps, out / "trajectory.csv")

        info = t.run([str(t.BIN / "tandem"), "record", "info", str(bag), "--json"])
        self.assertEqual(info.returncode, 0, info.stderr)
        described = json.loads(info.stdout)
        self.assertEqual(described["messages"], total)
        counts = {x["name"]: x["count"] for x in described["topics"]}
        for topic, per_step in PER_STEP.items():
            if topic == "tandem/allocation":   # recorded as its slices: each UAV's own topic
                for uav in range(1, UAVS + 1):
                    self.assertEqual(counts[f"tandem/allocation/uav{uav}"], steps, f"{topic}/uav{uav}")
                self.assertNotIn(topic, counts)
                continue
            self.assertEqual(counts[topic], steps * per_step, topic)
        # Each slice holds its own UAV's allocations only.
        for uav in range(1, UAVS + 1):
            names, rows = rec.table(f"tandem/allocation/uav{uav}")
            self.assertEqual({r[names.index("uav_id")] for r in rows}, {uav}, f"tandem/allocation/uav{uav}")

        csv_dir = out / "csv"
        exp = t.run([str(t.BIN / "tandem"), "record", "export", str(bag), "--csv", str(csv_dir)])
        self.assertEqual(exp.returncode, 0, exp.stderr)
        self.assertTrue((csv_dir / "state.csv").is_file())
        self.assert_same_trajectory(out / "trajectory.csv", csv_dir / "trajectory.csv")

    def check_mcap_independently(self, bag, rec, steps, plant_csv):
        """The npm readers' view of the file; returns its message count."""
        node = shutil.which("node")
        modules = t.BUILD / "js" / "node_modules"
        self.assertIsNotNone(node, "node is not installed (tools/install-deps.sh installs it)")
        self.assertTrue((modules / "@mcap" / "core").is_dir(),
                        f"{modules}: no @mcap/core (tools/test.sh installs tests/js/package.json there)")
        res = t.run([node, str(t.SOURCE / "tests" / "js" / "read_mcap.cjs"), str(bag)],
                    env={**os.environ, "NODE_PATH": str(modules)}, timeout=300)
        seen = json.loads(res.stdout.strip().splitlines()[-1]) if res.stdout.strip() else {"error": res.stderr}
        self.assertNotIn("error", seen, seen.get("error"))
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertTrue(seen["footer"] and seen["stream_done"], "the stream reader did not reach the footer")
        stats = seen["statistics"]
        self.assertIsNotNone(stats, "no Statistics record")
        # Every channel: both npm readers, the Statistics record and the Python reader agree, and
        # each equals what the run flew (PER_STEP x steps; the heartbeat and the rest: Python's).
        stats_by_id = rec.stats()   # one pass over the file
        python_counts = {t_.name: stats_by_id.get(t_.id, (0,))[0] for t_ in rec.topics}
        self.assertEqual(sorted(seen["channels"]), sorted(python_counts))
        expected = {topic: steps * n for topic, n in PER_STEP.items() if topic != "tandem/allocation"}
        expected.update({f"tandem/allocation/uav{u}": steps for u in range(1, UAVS + 1)})
        # The 3D scene the recorder derives: /tf and /scene, JSON, one of each every 50 steps
        # (50 ms of sim time) of the recorded states.
        scene_count = (steps + 49) // 50
        expected.update({"/tf": scene_count, "/scene": scene_count})
        for topic, schema in (("/tf", "foxglove.FrameTransforms"), ("/scene", "foxglove.SceneUpdate")):
            ch = seen["channels"][topic]
            self.assertEqual((ch["schema"], ch["schema_encoding"], ch["message_encoding"]), (schema, "jsonschema", "json"), topic)
        last_tf = seen["channels"]["/tf"]["last"]["sample"]["transforms"]
        self.assertEqual([x["child_frame_id"] for x in last_tf], ["payload", "uav1", "uav2"])
        head_rows = read_rows(plant_csv)
        final = head_rows[1][-1]
        self.assertAlmostEqual(last_tf[0]["translation"]["x"], float(final[head_rows[0].index("x_m")]), delta=0.05)
        scene = seen["channels"]["/scene"]["last"]["sample"]
        self.assertEqual([e["id"] for e in scene["entities"]], ["beam", "uav1", "uav2", "human_force", "reference"])
        reference = next(e for e in scene["entities"] if e["id"] == "reference")
        self.assertGreater(len(reference["lines"][0]["points"]), 20, "the recorded reference path")
        for topic, ch in seen["channels"].items():
            if topic in ("/tf", "/scene"):
                self.assertEqual(ch["indexed_count"], expected[topic], topic)
                continue
            self.assertEqual(ch["schema_encoding"], "omgidl", topic)
            self.assertEqual(ch["message_encoding"], "cdr", topic)
            self.assertEqual(ch["schema"], rec.topic(topic).type, topic)
            want = expected.get(topic, python_counts[topic])
            self.assertEqual((ch["indexed_count"], ch["stream_count"], int(stats["channelMessageCounts"][str(ch["id"])])),
                             (want, want, want), topic)
        self.assertEqual(int(stats["messageCount"]), sum(python_counts.values()))
        # Decoded fields equal the run's: every 500th plant state, against the plant's own
        # trajectory.csv row of that step (one row every 10 steps at 1 kHz), as exact doubles.
        head, rows = read_rows(plant_csv)
        states = seen["channels"]["tandem/state"].get("every_500") or []
        self.assertEqual(len(states), (steps + 499) // 500)
        for sample in states:
            step = int(sample["header"]["step"])
            row = rows[step // 10]
            self.assertEqual(float(row[head.index("t_s")]), sample["time_s"], f"state step {step}")
            for i, axis in enumerate("xyz"):
                self.assertEqual(float(row[head.index(f"{axis}_m")]), sample["position_m"][i], f"state step {step} {axis}")
        # The metadata record: the run's scenario, parameters, vendors and commit.
        meta = seen["metadata"]["tandem"]
        self.assertEqual(meta["scenario"], self.scenario.read_text())
        self.assertIn("control:", meta["parameters"])
        self.assertEqual(json.loads(meta["vendors"])["plant"], rec.tandem["vendors"]["plant"])
        self.assertIn("commit", meta)
        self.check_damaged_mcap(bag, int(stats["messageCount"]))
        return int(stats["messageCount"])

    def check_damaged_mcap(self, bag, total):
        """A recorder killed mid-flight leaves a file cut short: it reads up to its last whole
        record and says it was not closed. A corrupted chunk is an error naming the record."""
        data = bag.read_bytes()
        cut = bag.with_name("cut.mcap")
        cut.write_bytes(data[:len(data) // 2])
        part = recording.Recording(str(cut))
        self.assertFalse(part.complete)
        kept = sum(c for c, _, _ in part.stats().values())
        self.assertGreater(kept, 0)
        self.assertLess(kept, total)
        info = t.run([str(t.BIN / "tandem"), "record", "info", str(cut)])
        self.assertEqual(info.returncode, 0, info.stderr)
        self.assertIn("not closed by the recorder", info.stdout)
        # The first chunk's compressed records (opcode 0x06): overwrite their middle.
        at, chunk = 8, None
        while at + 9 <= len(data):
            op, length = data[at], int.from_bytes(data[at + 1:at + 9], "little")
            if op == 0x06:
                chunk = (at, length)
                break
            at += 9 + length
        self.assertIsNotNone(chunk, "no chunk in the recording")
        bad = bytearray(data)
        middle = chunk[0] + 9 + chunk[1] // 2
        bad[middle:middle + 64] = b"\xff" * 64
        broken = bag.with_name("broken.mcap")
        broken.write_bytes(bytes(bad))
        res = t.run([str(t.BIN / "tandem"), "record", "info", str(broken)])
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn(f"record at byte {chunk[0]}", res.stderr)
        self.assertNotIn("Traceback", res.stderr)

    def assert_same_trajectory(self, plant_csv, exported_csv):
        """The derived flight record is the plant's, byte for byte (both written by
        chain::FlightLog and runtime::write_trajectory_csv), the true human force included."""
        plant, derived = plant_csv.read_bytes(), exported_csv.read_bytes()
        if plant != derived:
            first = next(i for i, (a, b) in enumerate(zip(plant.splitlines(), derived.splitlines())) if a != b) \
                if plant.splitlines()[:1] == derived.splitlines()[:1] else 0
            self.fail(f"{exported_csv} differs from the plant's trajectory.csv ({len(derived)} vs {len(plant)} bytes), "
                      f"first at line {first + 1}")
        # The flight figures too: every key the derived summary shares with the plant's.
        ours = t.load_json(exported_csv.parent / "summary.json")
        theirs = t.load_json(plant_csv.parent / "summary.json")
        shared = [k for k in ours if k in theirs and k not in ("mode",)]
        self.assertGreaterEqual(len(shared), 15, shared)
        for key in shared:
            self.assertEqual(ours[key], theirs[key], key)
        self.assertEqual(ours["derived_from"]["steps_without_state"], 0)
        self.assertEqual(ours["derived_from"]["inputs_filled"], 0)

    def test_cyclonedds_mcap(self):
        self.fly_and_check("cyclone-mcap", ["--dds", "cyclonedds"], "cyclonedds")

    def test_cyclonedds_db3(self):
        self.fly_and_check("cyclone-db3", ["--dds", "cyclonedds"], "cyclonedds", "flight.db3")


if __name__ == "__main__":
    t.main()
