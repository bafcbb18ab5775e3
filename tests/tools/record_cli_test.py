"""`tandem record info|export` on a synthetic recording (CDR encoded in plot_test from the IDL),
and its errors: a missing file, a file that is neither MCAP nor SQLite, SQLite without rosbag2's tables, a
sample that does not decode. The real recorder, and its MCAP files (also truncated and corrupted), are tested in
tests/integration/recorder_test.py."""

import csv
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

from plot_test import write_recording  # the synthetic recording (same directory)

SOURCE_DIR = Path(os.environ.get("TANDEM_SOURCE_DIR") or Path(__file__).resolve().parents[2])
TANDEM = SOURCE_DIR / "tools" / "tandem"


def tandem(*args):
    return subprocess.run([sys.executable, str(TANDEM), *map(str, args)], capture_output=True,
                          text=True, timeout=120)


class RecordCommand(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="tandem-record-test-")
        cls.root = Path(cls.tmp)
        cls.bag = write_recording(cls.root / "flight.db3")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_info_table_and_json(self):
        res = tandem("record", "info", self.bag)
        self.assertEqual(res.returncode, 0, res.stderr)
        lines = {line.split()[0]: line.split() for line in res.stdout.splitlines() if line.startswith("tandem/")}
        self.assertEqual(lines["tandem/state"][1:3], ["tandem::PlantState", "400"])
        self.assertEqual(lines["tandem/rotor_cmd"][2], "800")
        self.assertIn("lockstep run, recorder on cyclonedds", res.stdout)
        res = tandem("record", "info", self.bag, "--json")
        self.assertEqual(res.returncode, 0, res.stderr)
        info = json.loads(res.stdout)
        counts = {t["name"]: t["count"] for t in info["topics"]}
        self.assertEqual(counts["tandem/allocation"], 800)
        self.assertEqual(counts["tandem/status"], 1)
        self.assertEqual(info["messages"], 400 * 9 + 1)
        rate = {t["name"]: t["rate_hz"] for t in info["topics"]}["tandem/state"]
        self.assertAlmostEqual(rate, 1000.0, places=6)   # one state per ms of receive time

    def test_export_topics_and_trajectory(self):
        out = self.root / "csv"
        res = tandem("record", "export", self.bag, "--csv", out)
        self.assertEqual(res.returncode, 0, res.stderr)
        with open(out / "state.csv", newline="") as f:
            rows = list(csv.reader(f))
        head = rows[0]
        self.assertEqual(head[:5], ["receive_ns", "source_ns", "header.seq", "header.stamp_ns", "header.step"])
        self.assertEqual(len(rows) - 1, 400)
        self.assertEqual(rows[101][head.index("header.step")], "100")
        self.assertEqual(float(rows[101][head.index("position_m[2]")]), 100 * 0.001)
        with open(out / "status.csv", newline="") as f:
            status = list(csv.DictReader(f))
        self.assertEqual(status[0]["service"], "agent-1")
        self.assertEqual(status[0]["to_mode"], "emergency")
        with open(out / "trajectory.csv", newline="") as f:
            traj = list(csv.reader(f))
        # The plant's own columns (tandem-record-derive runs chain::FlightLog), the true human
        # force included: the state carries it.
        self.assertEqual(traj[16][traj[0].index("fh_x_n")], "4")      # step 150: pushed
        self.assertEqual(traj[21][traj[0].index("fh_x_n")], "0")      # step 200: released
        with open(out / "summary.json") as f:
            summary = json.load(f)
        self.assertEqual(summary["steps"], 400)
        self.assertEqual(summary["derived_from"]["steps_without_state"], 0)
        self.assertAlmostEqual(summary["final_position_m"][2], 399 * 0.001, places=12)
        self.assertAlmostEqual(summary["force_impulse_ns"][0], 0.0)   # the reference's gated force is 0 here
        self.assertEqual(traj[0][:4], ["t_s", "x_m", "y_m", "z_m"])
        self.assertEqual(len(traj) - 1, 40)
        self.assertEqual(traj[3][traj[0].index("t_s")], "%.17g" % (20 * 0.001))   # header, steps 0, 10, 20
        self.assertEqual(traj[2][traj[0].index("w_2_3_radps")], "604")

    def test_errors_are_named(self):
        res = tandem("record", "info", self.root / "nope.db3")
        self.assertEqual(res.returncode, 2)
        self.assertIn("nope.db3", res.stderr)
        self.assertIn("no such file", res.stderr)
        text = self.root / "text.db3"
        text.write_text("hello\n" * 200)
        res = tandem("record", "info", text)
        self.assertEqual(res.returncode, 1, res.stderr)
        self.assertIn("neither MCAP nor an SQLite file", res.stderr)
        empty = self.root / "empty.db3"
        sqlite3.connect(empty).execute("CREATE TABLE x(a)").connection.close()
        res = tandem("record", "info", empty)
        self.assertEqual(res.returncode, 1, res.stderr)
        self.assertIn("no table messages, topics", res.stderr)
        broken = self.root / "broken.db3"
        shutil.copy(self.bag, broken)
        db = sqlite3.connect(broken)
        db.execute("UPDATE messages SET data = X'0001000001' WHERE id = 7")
        db.commit()
        db.close()
        res = tandem("record", "export", broken, "--csv", self.root / "broken-csv")
        self.assertEqual(res.returncode, 1, res.stderr)
        self.assertIn("message 7", res.stderr)
        self.assertIn("does not decode", res.stderr)
        self.assertNotIn("Traceback", res.stderr)
        res = tandem("record")
        self.assertEqual(res.returncode, 2)
        self.assertIn("expected an action", res.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
