"""Shared helpers of the system tests: locate the build, run tandem-sim and `tandem run`,
read trajectories. Every DDS process runs loopback-only (the project's default profile) on
the domain id CTest assigned to the test (TANDEM_DOMAIN_ID)."""
from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("TANDEM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("TANDEM_BUILD_DIR", SOURCE / "build"))
BIN = BUILD / "bin"

VENDOR_LIBRARY = {"fastdds": "libfastrtps", "cyclonedds": "libddsc"}
SERVICES = ["force-bridge", "admittance", "position-ctrl", "attitude-ctrl", "allocator", "agent-1", "agent-2", "plant"]


def write_scenario(directory: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = Path(directory) / name
    path.write_text(text)
    return path


# One 4 N push along x: its fault-free tracking error stays under 5 cm (tests/fault, tests/hosts).
X_PUSH_SCENARIO = """
name: test-x-push
duration_s: 9.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
"""
PUSH_SCENARIO = """
name: test-push
duration_s: 9.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
  - {start_s: 4.5, duration_s: 1.0, force_n: [0.0, -3.0, 0.0]}
"""


def run(cmd: list[str], timeout: float = 300, env: dict | None = None) -> subprocess.CompletedProcess:
    full_env = dict(os.environ)
    if env:
        full_env.update(env)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=full_env)


def tandem_sim(scenario: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return run([str(BIN / "tandem-sim"), "--scenario", str(scenario), "--out", str(out), "--quiet", *extra])


def tandem_run(scenario: Path, out: Path, *extra: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return run([str(BIN / "tandem"), "run", "--scenario", str(scenario), "--out", str(out), *extra], timeout=timeout)


def read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def max_abs_difference(a: Path, b: Path) -> tuple[float, str]:
    """Largest |a - b| over every column and row, and where it is. Differing headers, row
    counts or row lengths, and a value that is not finite (NaN, inf) in either file, raise
    AssertionError: no comparison passes on NaN (NaN - x is NaN, and NaN > worst is false)."""
    ha, ra = read_csv(a)
    hb, rb = read_csv(b)
    if ha != hb:
        raise AssertionError(f"column headers differ: {ha} vs {hb}")
    if len(ra) != len(rb):
        raise AssertionError(f"row counts differ: {len(ra)} vs {len(rb)}")
    worst, where = 0.0, ""
    for i, (x, y) in enumerate(zip(ra, rb)):
        if len(x) != len(ha) or len(y) != len(ha):
            raise AssertionError(f"row {i}: {len(x)} and {len(y)} values for {len(ha)} columns")
        for name, u, v in zip(ha, x, y):
            if not (math.isfinite(u) and math.isfinite(v)):
                raise AssertionError(f"row {i} column {name}: {u} vs {v} (not finite)")
            d = abs(u - v)
            if d > worst:
                worst, where = d, f"row {i} column {name}"
    return worst, where


def first_text_difference(a: Path, b: Path) -> str | None:
    """Where two trajectory files first differ as text (line, column, both values), or None
    when they are the same bytes. Both are written with %.17g, which round-trips every double:
    the same text is the same bits (and -0 differs from 0)."""
    da, db = Path(a).read_bytes(), Path(b).read_bytes()
    if da == db:
        return None
    la, lb = da.decode().split("\n"), db.decode().split("\n")
    header = la[0].split(",")
    if la[0] != lb[0]:
        return f"column headers differ: {la[0]!r} vs {lb[0]!r}"
    if len(la) != len(lb):
        return f"row counts differ: {len(la) - 2} vs {len(lb) - 2} ({a} vs {b})"
    for i, (x, y) in enumerate(zip(la[1:], lb[1:])):
        if x == y:
            continue
        xs, ys = x.split(","), y.split(",")
        if len(xs) != len(ys):
            return f"row {i}: {len(xs)} vs {len(ys)} values"
        for name, u, v in zip(header, xs, ys):
            if u != v:
                return f"row {i} column {name}: {u} vs {v}"
    return "the files differ in bytes outside the values"


def assert_same_trajectory(test, expected: Path, got: Path, what: str = "differs from tandem-sim"):
    """Bit for bit: the trajectory files are the same bytes."""
    where = first_text_difference(expected, got)
    test.assertIsNone(where, f"{what}: first difference at {where}")


def load_json(path: Path):
    return json.loads(Path(path).read_text())


def tempdir() -> tempfile.TemporaryDirectory:
    return tempfile.TemporaryDirectory(prefix="tandem-test-")


def assert_vendor_libraries(test: unittest.TestCase, procs: list[dict], vendor_of) -> None:
    """Every process of processes.json ran the vendor vendor_of(process) says, mapped that
    vendor's library and not the other vendor's."""
    for p in procs:
        vendor = vendor_of(p)
        other = "cyclonedds" if vendor == "fastdds" else "fastdds"
        test.assertEqual(p["vendor"], vendor, p)
        test.assertIn(VENDOR_LIBRARY[vendor], p["dds_library"] or "", p)
        mapped = " ".join(p.get("dds_libraries_mapped") or [])
        test.assertNotIn(VENDOR_LIBRARY[other], mapped, f"{p['name']} also mapped {other}")


class AgainstTheSimulator(unittest.TestCase):
    """A test case class whose flights are compared with tandem-sim's: setUpClass writes the
    class's SCENARIO into a temporary directory (cls.root, cls.scenario) and flies it in
    process once (cls.reference: that flight's trajectory.csv)."""

    SCENARIO = PUSH_SCENARIO

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempdir()
        cls.root = Path(cls.tmp.name)
        cls.scenario = write_scenario(cls.root, cls.SCENARIO)
        sim = tandem_sim(cls.scenario, cls.root / "sim")
        assert sim.returncode == 0, sim.stderr
        cls.reference = cls.root / "sim" / "trajectory.csv"

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()


# CTest reports a test that exits with this code as skipped (SKIP_RETURN_CODE in every
# tests/*/CMakeLists.txt that registers these scripts).
SKIP_RETURN_CODE = 77


def main():
    """unittest.main for a test script CTest runs: exit 0 if every case passed, 1 if any
    failed, SKIP_RETURN_CODE if every case was skipped (nothing ran), so that CTest shows a
    skipped test as skipped rather than as passed. A script whose cases may be skipped on
    their own holds only those cases: a partly skipped script would pass in CTest."""
    program = unittest.main(verbosity=2, exit=False)
    result = program.result
    if not result.wasSuccessful():
        sys.exit(1)
    if result.skipped and result.testsRun <= len(result.skipped):
        reasons = sorted({reason for _, reason in result.skipped})
        print(f"every case skipped: {'; '.join(reasons)}", file=sys.stderr)
        sys.exit(SKIP_RETURN_CODE)
    sys.exit(0)
