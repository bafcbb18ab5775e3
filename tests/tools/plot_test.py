"""Tests of tools/plot: a synthetic run (take-off, human push along x, landing) is written as
trajectory.csv + summary.json and plotted; inputs with faults must give clear errors."""
from __future__ import annotations

import csv
import json
import math
import os
import sqlite3
import struct
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SYSTEM_PYTHON = "/usr/bin/python3"


def _has_plot_dependencies() -> bool:
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError:
        return False
    return True


# The plotting stack is Debian's python3-numpy/python3-matplotlib. When the interpreter that
# runs the tests lacks them (a pyenv or virtualenv first in PATH) but the system one has them,
# run the same unittest command under the system interpreter instead.
if (not _has_plot_dependencies() and os.environ.get("TANDEM_PLOT_TEST_REEXEC") != "1"
        and os.path.exists(SYSTEM_PYTHON)
        and os.path.realpath(SYSTEM_PYTHON) != os.path.realpath(sys.executable)):
    os.environ["TANDEM_PLOT_TEST_REEXEC"] = "1"
    if "-m unittest" in sys.argv[0]:  # python3 -m unittest ... (as CTest runs it)
        os.execv(SYSTEM_PYTHON, [SYSTEM_PYTHON, "-m", "unittest"] + sys.argv[1:])
    if os.path.isfile(sys.argv[0]):  # python3 plot_test.py
        os.execv(SYSTEM_PYTHON, [SYSTEM_PYTHON] + sys.argv)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import numpy as np  # noqa: E402

SOURCE_DIR = Path(os.environ.get("TANDEM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
PLOT = SOURCE_DIR / "tools" / "plot"
sys.path.insert(0, str(SOURCE_DIR / "tools"))

from tandem_plot import derived  # noqa: E402
from tandem_plot.data import PlotInputError, load_run  # noqa: E402
from tandem_plot.events import TimeDecor, events_from_summary  # noqa: E402
from tandem_plot.figures import Context, fig5_states, fig6_inputs, rotors  # noqa: E402

# ---------------------------------------------------------------------------------------------
# Synthetic run

BASE_COLUMNS = [
    "t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "phi_rad", "theta_rad", "psi_rad",
    "p_radps", "q_radps", "r_radps", "x_ref_m", "y_ref_m", "z_ref_m", "phi_des_rad",
    "theta_des_rad", "psi_des_rad", "u_th_n", "u_m1_nm", "u_m2_nm", "u_m3_nm", "fh_x_n", "fh_y_n",
    "fh_z_n", "kv1", "kv2", "kv3",
]
ROTORS = [f"w_{u}_{r}_radps" for u in (1, 2) for r in (1, 2, 3, 4)]
G, MASS, K_F = 9.81, 3.25, 1.0e-5
INERTIA = (3.039, 0.051, 3.072)
M_VIRTUAL, C_VIRTUAL = 0.95, 1.54
PUSH = (7.0, 12.0, 1.7)  # start s, end s, force N along x
TAKEOFF = (0.0, 4.0, 0.0, 1.5)  # t0, t1, z0, z1
LANDING = (20.0, 24.0, 1.5, 0.0)
DURATION = 26.0
RATE_HZ = 100


def quintic(t: float, t0: float, t1: float, a: float, b: float) -> tuple[float, float, float]:
    """Position, velocity, acceleration of a rest-to-rest quintic from a (t0) to b (t1)."""
    if t <= t0:
        return a, 0.0, 0.0
    if t >= t1:
        return b, 0.0, 0.0
    T = t1 - t0
    s = (t - t0) / T
    h = b - a
    return (a + h * (10 * s**3 - 15 * s**4 + 6 * s**5),
            h * (30 * s**2 - 60 * s**3 + 30 * s**4) / T,
            h * (60 * s - 180 * s**2 + 120 * s**3) / T**2)


def push_force(t: float) -> float:
    t0, t1, f = PUSH
    ramp = 0.3
    if t < t0 or t > t1:
        return 0.0
    return f * min(1.0, (t - t0) / ramp, (t1 - t) / ramp)


def synthetic_rows(with_velocity_ref: bool = False) -> tuple[list[str], list[list[float]]]:
    """A realistic-looking run at 100 Hz: quintic take-off to 1.5 m in 4 s, a human push along x
    through the admittance M a + C v = f_h (moves x by about 5 m), a quintic landing."""
    dt = 1.0 / RATE_HZ
    n = int(round(DURATION * RATE_HZ)) + 1
    names = BASE_COLUMNS + ROTORS + (["vx_ref_mps", "vy_ref_mps", "vz_ref_mps"] if with_velocity_ref else []) \
        + ["debug_unknown_column"]
    rows = []
    x_ref = vx_ref = 0.0
    x = y = z = vx = vy = vz = 0.0
    phi = theta = psi = 0.0
    theta_des_prev = phi_des_prev = 0.0
    rate_prev = (0.0, 0.0, 0.0)
    kv = [1.0, 1.0, 1.0]
    tau = 0.25
    for k in range(n):
        t = k * dt
        fx = push_force(t)
        ax_ref = (fx - C_VIRTUAL * vx_ref) / M_VIRTUAL
        if t < LANDING[0]:
            z_ref, vz_ref, az_ref = quintic(t, *TAKEOFF)
        else:
            z_ref, vz_ref, az_ref = quintic(t, *LANDING)
        y_ref, vy_ref = 0.0, 0.0
        # Closed loop as a lag of the reference plus a small wobble.
        envelope = 0.2 + 0.8 * quintic(t, 3.0, 5.0, 0.0, 1.0)[0] - 0.8 * quintic(t, 19.0, 21.0, 0.0, 1.0)[0]
        wobble = 0.01 * math.sin(2 * math.pi * 0.7 * t) * envelope
        ax_cmd = (x_ref - x) / tau**2 + (vx_ref - vx) * 2 / tau
        ay_cmd = (y_ref + wobble - y) / tau**2 + (vy_ref - vy) * 2 / tau
        az_cmd = (z_ref - z) / tau**2 + (vz_ref - vz) * 2 / tau + az_ref
        theta_des = math.atan2(ax_cmd, G + az_cmd)
        phi_des = -math.atan2(ay_cmd, G + az_cmd)
        psi_des = 0.0
        u_th = MASS * math.sqrt(ax_cmd**2 + ay_cmd**2 + (G + az_cmd) ** 2)
        if k == 0:
            phi_des_prev, theta_des_prev = phi_des, theta_des
        rates = ((phi_des - phi_des_prev) / dt, (theta_des - theta_des_prev) / dt, 0.0)
        if k == 0:
            rate_prev = rates
        start = quintic(t, 0.0, 0.5, 0.0, 1.0)[0]  # controller output ramps in after arming
        moments = [start * INERTIA[i] * (rates[i] - rate_prev[i]) / dt * 0.2 for i in range(3)]
        moments[2] += 0.002 * math.sin(0.5 * t)
        rows.append([t, x, y, z, vx, vy, vz, phi, theta, psi, rates[0], rates[1], rates[2],
                     x_ref, y_ref, z_ref, phi_des, theta_des, psi_des, u_th, *moments,
                     fx, 0.0, 0.0, *kv]
                    + [math.sqrt(max(u_th / 8.0 + 0.4 * s * moments[i % 3], 0.0) / K_F)
                       for i, s in enumerate((1, -1, 1, -1, -1, 1, -1, 1))]
                    + ([vx_ref, vy_ref, vz_ref] if with_velocity_ref else [])
                    + [42.0])
        # Integrate.
        x_ref += vx_ref * dt
        vx_ref += ax_ref * dt
        x += vx * dt
        y += vy * dt
        z += vz * dt
        vx += ax_cmd * dt
        vy += ay_cmd * dt
        vz += (az_cmd) * dt
        phi += (phi_des - phi) * dt / 0.08
        theta += (theta_des - theta) * dt / 0.08
        psi = 0.003 * math.sin(0.9 * t)
        err = abs(x_ref - x) + abs(z_ref - z)
        kv = [kv[0] + 0.2 * err * dt, kv[1] + 0.05 * abs(y) * dt, kv[2] + 0.2 * abs(z_ref - z) * dt]
        theta_des_prev, phi_des_prev, rate_prev = theta_des, phi_des, rates
    return names, rows


def write_run(directory: Path, names=None, rows=None, summary: dict | None = None,
              with_velocity_ref: bool = False) -> Path:
    if names is None:
        names, rows = synthetic_rows(with_velocity_ref)
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "trajectory.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in rows:
            w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])
    if summary is not None:
        (directory / "summary.json").write_text(json.dumps(summary))
    return directory


SUMMARY = {
    "scenario": "synthetic-push-x",
    "rotor": {"speed_min_radps": 100.0, "speed_max_radps": 1000.0},
    "failsafe_events": [
        {"t_s": 15.2, "service": "position-ctrl", "from": "active", "to": "standby", "reason": "stale state"},
        {"t_s": 16.0, "service": "position-ctrl", "from": "standby", "to": "active", "reason": "recovered"},
        {"service": "allocator", "from": "active", "to": "hold"},  # no t_s: ignored with a warning
    ],
    "faults": [{"kind": "drop", "target": "state", "t_s": 15.0}],
}


def png_info(path: Path) -> tuple[int, int]:
    """(width, height) of a PNG, asserting the signature and the IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert data[12:16] == b"IHDR", f"{path} has no IHDR chunk first"
    return struct.unpack(">II", data[16:24])


def run_plot(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(PLOT), *map(str, args)], capture_output=True, text=True,
                          timeout=240)


FIGURE_FILES = ["fig5_states.png", "fig6_inputs.png", "fig4c_path.png", "rotors.png"]


class SyntheticRunTest(unittest.TestCase):
    """The generator itself: the run the other tests rely on has the intended shape."""

    def test_shape(self):
        names, rows = synthetic_rows()
        a = np.asarray(rows)
        col = {n: a[:, i] for i, n in enumerate(names)}
        self.assertAlmostEqual(col["z_ref_m"][int(4.0 * RATE_HZ)], 1.5, places=6)
        self.assertAlmostEqual(col["z_ref_m"].max(), 1.5, places=6)
        self.assertAlmostEqual(col["z_ref_m"][-1], 0.0, places=6)
        self.assertTrue(4.0 < col["x_ref_m"][-1] < 6.0, col["x_ref_m"][-1])
        self.assertLess(abs(col["x_m"][-1] - col["x_ref_m"][-1]), 0.1)
        self.assertTrue(np.all(col["w_1_1_radps"] > 100) and np.all(col["w_1_1_radps"] < 1000))


class CommandLineTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="tandem-plot-")
        self.root = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def assertUserError(self, proc, *needles):
        self.assertEqual(proc.returncode, 2, proc.stderr)
        self.assertNotIn("Traceback", proc.stderr)
        for needle in needles:
            self.assertIn(needle, proc.stderr)

    def test_help(self):
        proc = run_plot("--help")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        for word in ("--out", "--title", "fig5_states", "rotors", "normalised"):
            self.assertIn(word, proc.stdout)

    def test_writes_all_figures_into_default_directory(self):
        run = write_run(self.root / "run", summary=SUMMARY)
        proc = run_plot(run)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        for name in FIGURE_FILES:
            path = run / "figures" / name
            self.assertTrue(path.is_file(), f"{name} not written")
            self.assertIn(str(path), proc.stdout)
            width, height = png_info(path)
            self.assertGreaterEqual(width, 900, name)
            self.assertGreaterEqual(height, 700, name)
            self.assertGreater(path.stat().st_size, 30_000, f"{name} is suspiciously small")
        # The entry without t_s is reported, not fatal.
        self.assertIn("failsafe_events[2]", proc.stderr)

    def test_out_title_only_and_no_summary(self):
        run = write_run(self.root / "run")  # no summary.json
        out = self.root / "deep" / "figs"
        proc = run_plot(run, "--out", out, "--title", "my run", "--only", "fig6_inputs",
                        "--only", "fig4c_path")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertEqual(sorted(p.name for p in out.iterdir()), ["fig4c_path.png", "fig6_inputs.png"])
        self.assertFalse((run / "figures").exists())

    def test_logged_velocity_reference(self):
        run = write_run(self.root / "run", with_velocity_ref=True)
        proc = run_plot(run, "--only", "fig5_states")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        png_info(run / "figures" / "fig5_states.png")

    def test_missing_column_is_named(self):
        names, rows = synthetic_rows()
        drop = names.index("kv2")
        run = write_run(self.root / "run", [n for i, n in enumerate(names) if i != drop],
                        [[v for i, v in enumerate(r) if i != drop] for r in rows])
        proc = run_plot(run)
        self.assertUserError(proc, "'kv2'", "rotors", "trajectory.csv")
        self.assertFalse((run / "figures" / "fig5_states.png").exists(), "nothing is written on error")
        # The figures that do not need the column still work.
        proc = run_plot(run, "--only", "fig5_states")
        self.assertEqual(proc.returncode, 0, proc.stderr)

    def test_missing_state_column_is_named(self):
        names, rows = synthetic_rows()
        drop = names.index("theta_des_rad")
        run = write_run(self.root / "run", [n for i, n in enumerate(names) if i != drop],
                        [[v for i, v in enumerate(r) if i != drop] for r in rows])
        self.assertUserError(run_plot(run, "--only", "fig5_states"), "'theta_des_rad'", "fig5_states")

    def test_no_rotor_columns(self):
        names, rows = synthetic_rows()
        keep = [i for i, n in enumerate(names) if not n.startswith("w_")]
        run = write_run(self.root / "run", [names[i] for i in keep], [[r[i] for i in keep] for r in rows])
        self.assertUserError(run_plot(run, "--only", "rotors"), "w_<uav>_<rotor>_radps")

    def test_missing_directory_and_file(self):
        self.assertUserError(run_plot(self.root / "nope"), str(self.root / "nope"), "no such file")
        (self.root / "empty").mkdir()
        self.assertUserError(run_plot(self.root / "empty"), "trajectory.csv", "not found")

    def test_malformed_value_names_column_and_line(self):
        names, rows = synthetic_rows()
        rows[10][names.index("vy_mps")] = "fast"
        run = write_run(self.root / "run", names, rows)
        self.assertUserError(run_plot(run), "trajectory.csv:12", "'vy_mps'", "'fast'")

    def test_short_row_and_header_only(self):
        names, rows = synthetic_rows()
        rows[3] = rows[3][:-2]
        run = write_run(self.root / "run", names, rows)
        self.assertUserError(run_plot(run), "trajectory.csv:5", "expected")
        run2 = write_run(self.root / "run2", names, [])
        self.assertUserError(run_plot(run2), "no data rows")

    def test_invalid_summary(self):
        run = write_run(self.root / "run")
        (run / "summary.json").write_text("{not json")
        self.assertUserError(run_plot(run), "summary.json", "not valid JSON")
        (run / "summary.json").write_text("[1, 2]")
        self.assertUserError(run_plot(run), "summary.json", "JSON object")

    def test_bad_options(self):
        run = write_run(self.root / "run")
        self.assertUserError(run_plot(run, "--only", "fig7"), "fig7")
        self.assertUserError(run_plot(run, "--rotor-limits", "900", "100"), "--rotor-limits")


class LibraryTest(unittest.TestCase):
    """Parts of the plotting package that the figures are built from."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="tandem-plot-lib-")
        cls.run_dir = write_run(Path(cls.tmp.name) / "run", summary=SUMMARY)
        cls.data = load_run(cls.run_dir)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def context(self, events=()):
        run = self.data
        intervals = derived.human_force_intervals(run.t, derived.stack(run, derived.HUMAN_FORCE))
        decor = TimeDecor((float(run.t[0]), float(run.t[-1])), intervals, list(events))
        return Context("test", decor, run.rotor_limits()), intervals

    def test_unknown_columns_are_kept_but_harmless(self):
        self.assertTrue(self.data.has("debug_unknown_column"))
        self.assertEqual([c[2] for c in self.data.rotor_columns()], ROTORS)

    def test_force_intervals(self):
        t = np.arange(10) * 0.1
        f = np.zeros((10, 3))
        f[2:4, 0] = 1.0
        f[6, 2] = -0.5
        f[9, 1] = 2.0
        np.testing.assert_allclose(derived.human_force_intervals(t, f), [(0.2, 0.4), (0.6, 0.7), (0.9, 0.9)])
        self.assertEqual(derived.human_force_intervals(t, np.zeros((10, 3))), [])
        f[:] = 1.0
        self.assertEqual(derived.human_force_intervals(t, f), [(0.0, 0.9)])
        # Below the threshold counts as zero.
        self.assertEqual(derived.human_force_intervals(t, f * 1e-4, threshold_n=1e-3), [])
        # The synthetic push.
        (t0, t1), = derived.human_force_intervals(self.data.t, derived.stack(self.data, derived.HUMAN_FORCE))
        self.assertAlmostEqual(t0, PUSH[0], delta=0.02)
        self.assertAlmostEqual(t1, PUSH[1], delta=0.02)

    def test_normalise(self):
        e, peak = derived.normalise(np.array([0.0, 0.5, 2.0, np.nan, 1.0]))
        self.assertEqual(peak, 2.0)
        np.testing.assert_allclose(e[[0, 1, 2, 4]], [0.0, 0.25, 1.0, 0.5])
        self.assertTrue(np.isnan(e[3]))
        e, peak = derived.normalise(np.zeros(4))
        self.assertEqual(peak, 0.0)
        np.testing.assert_array_equal(e, np.zeros(4))

    def test_orientation_error_wraps(self):
        from tandem_plot.data import RunData
        cols = {n: np.zeros(2) for n in derived.ATTITUDE + derived.ATTITUDE_DES}
        cols["psi_rad"] = np.array([math.pi - 0.01, 0.0])
        cols["psi_des_rad"] = np.array([-math.pi + 0.01, 0.1])
        err = derived.orientation_error(RunData(columns=cols))
        np.testing.assert_allclose(err, [0.02, 0.1], atol=1e-12)

    def test_velocity_reference_source(self):
        v_ref, source = derived.velocity_reference(self.data)
        self.assertNotEqual(source, "logged")
        names, rows = synthetic_rows(with_velocity_ref=True)
        a = np.asarray(rows)
        i = names.index("vx_ref_mps")
        # The derivative of x_ref matches the logged reference velocity.
        np.testing.assert_allclose(v_ref[1:-1, 0], a[1:-1, i], atol=0.02)
        run = write_run(Path(self.tmp.name) / "vref", names, rows)
        v_logged, source = derived.velocity_reference(load_run(run))
        self.assertEqual(source, "logged")
        np.testing.assert_allclose(v_logged[:, 0], a[:, i], rtol=1e-5, atol=1e-6)

    def test_events_from_summary(self):
        events, warnings = events_from_summary(SUMMARY)
        self.assertEqual([(e.t_s, e.kind) for e in events],
                         [(15.0, "fault"), (15.2, "failsafe"), (16.0, "failsafe")])
        self.assertIn("active\u2192standby", events[1].label)
        self.assertEqual(len(warnings), 1)
        self.assertEqual(events_from_summary({}), ([], []))
        _, warnings = events_from_summary({"faults": "oops"})
        self.assertIn("'faults' is not a list", warnings[0])

    def _vertical_lines_at(self, ax, x):
        return [ln for ln in ax.get_lines()
                if len(ln.get_xdata()) == 2 and np.allclose(np.asarray(ln.get_xdata(), float), x)]

    def test_fig5_has_grid_shading_and_event_lines(self):
        events, _ = events_from_summary(SUMMARY)
        ctx, intervals = self.context(events)
        fig = fig5_states(self.data, ctx)
        axes = [ax for ax in fig.axes]
        self.assertEqual(len(axes), 12)
        for ax in axes:
            self.assertEqual(len(ax.patches), len(intervals), "one shaded band per push")
            for e in events:
                self.assertEqual(len(self._vertical_lines_at(ax, e.t_s)), 1, f"event at {e.t_s}")
        # Bottom row: normalised errors in [0, 1] with a maximum of 1.
        for ax in axes[9:]:
            y = np.asarray(ax.get_lines()[0].get_ydata(), float)
            self.assertAlmostEqual(np.nanmax(y), 1.0)
            self.assertGreaterEqual(np.nanmin(y), 0.0)
            self.assertIn("/ max", ax.get_ylabel())
        # Top row: desired (dashed) and actual curves.
        styles = sorted(ln.get_linestyle() for ln in axes[0].get_lines()[:2])
        self.assertEqual(styles, ["-", "--"])

    def test_fig6_and_rotors(self):
        ctx, intervals = self.context()
        fig = fig6_inputs(self.data, ctx)
        self.assertEqual(len(fig.axes), 4)
        for ax in fig.axes:
            self.assertEqual(len(ax.patches), len(intervals))
        np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), self.data.col("u_th_n"))
        fig = rotors(self.data, ctx)
        self.assertEqual(len(fig.axes), 2 + 2)  # two UAVs, force, gains
        self.assertEqual(self.data.rotor_limits(), (100.0, 1000.0))
        for ax in fig.axes[:2]:
            self.assertEqual(len([ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]), 4)
            # Limits far from the data (which stay within 600-660 rad/s): stated as margins, the scale stays readable.
            notes = " ".join(t.get_text() for t in ax.texts)
            self.assertIn("= 1000 rad/s", notes)
            self.assertIn("= 100 rad/s", notes)
            self.assertLess(ax.get_ylim()[1], 700)
        # Limits close to the data are drawn as horizontal lines.
        speeds = np.concatenate([self.data.col(n) for _, _, n in self.data.rotor_columns()])
        lo, hi = float(speeds.min()) - 2.0, float(speeds.max()) + 2.0
        ctx.rotor_limits = (lo, hi)
        fig = rotors(self.data, ctx)
        for ax in fig.axes[:2]:
            levels = [ln.get_ydata()[0] for ln in ax.get_lines()
                      if len(ln.get_ydata()) == 2 and ln.get_ydata()[0] == ln.get_ydata()[1]]
            self.assertEqual(sorted(levels), [lo, hi])

    def test_missing_column_error_message(self):
        from tandem_plot.data import RunData
        with self.assertRaises(PlotInputError) as cm:
            RunData(columns={"t_s": np.zeros(2)}, source="x.csv").col("u_th_n")
        self.assertIn("'u_th_n'", str(cm.exception))


# ---------------------------------------------------------------------------------------------
# A synthetic recording in the recorder's layout (docs/recording.md), CDR-encoded here from the
# IDL; tests/integration/recorder_test.py checks the decoder against the C++ encoder.

from tandem_cli import recording as rec_module  # noqa: E402
from tandem_plot.figures import latency  # noqa: E402

IDL_DIR = SOURCE_DIR / "idl" / "tandem"
PRIMITIVE_FORMAT = {"double": "d", "boolean": "?", "uint8": "B", "uint32": "I", "int64": "q",
                    "uint64": "Q"}
# Publication delays of each stage after the state of its step, in µs (the hops are the differences).
STAGE_DELAY_US = {"tandem/state": 0, "tandem/human_wrench": 40, "tandem/reference": 100,
                  "tandem/setpoint": 180, "tandem/wrench_cmd": 250, "tandem/allocation": 300,
                  "tandem/rotor_cmd": 420}


def cdr_encode(structs, type_name, values):
    """XCDR1 little endian with its encapsulation header; `values` maps field paths to values."""
    out = bytearray()

    def put(s, prefix):
        for f in s.fields:
            for i in range(f.array or 1):
                name = prefix + f.name + (f"[{i}]" if f.array else "")
                if f.is_string:
                    raw = str(values.get(name, "")).encode() + b"\0"
                    out.extend(b"\0" * ((-len(out)) % 4))
                    out.extend(struct.pack("<I", len(raw)) + raw)
                elif f.is_primitive:
                    code = PRIMITIVE_FORMAT[f.idl_type]
                    size = struct.calcsize(code)
                    out.extend(b"\0" * ((-len(out)) % size))
                    out.extend(struct.pack("<" + code, values.get(name, 0)))
                else:
                    put(rec_module.idlparse.struct_by_name(structs, f.idl_type), name + ".")

    put(rec_module.idlparse.struct_by_name(structs, type_name), "")
    return b"\x00\x01\x00\x00" + bytes(out)


def write_recording(path: Path, steps: int = 400, dt: float = 0.001, every: int = 10):
    structs = rec_module.idlparse.parse_files(sorted(str(p) for p in IDL_DIR.glob("*.idl")))
    topics = {"tandem/state": "tandem::PlantState", "tandem/human_wrench": "tandem::HumanWrench",
              "tandem/reference": "tandem::Reference", "tandem/setpoint": "tandem::AttitudeSetpoint",
              "tandem/wrench_cmd": "tandem::WrenchCmd", "tandem/allocation": "tandem::Allocation",
              "tandem/rotor_cmd": "tandem::RotorCmd", "tandem/status": "tandem::FailsafeStatus"}
    db = sqlite3.connect(path)
    db.executescript("""
        CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER, metadata TEXT);
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT,
                            offered_qos_profiles TEXT);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB,
                              source_timestamp INTEGER);""")
    ids = {}
    for i, (name, type_name) in enumerate(topics.items(), 1):
        db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", (i, name, type_name))
        ids[name] = i
    base = 1_700_000_000_000_000_000
    for k in range(steps):
        t = k * dt
        stamp0 = base + k * 1_000_000
        common = {"header.step": k}
        samples = {
            "tandem/state": [{"position_m[0]": 0.5 * t, "position_m[2]": t, "velocity_mps[2]": 1.0,
                              "attitude_rad[0]": 0.01 * math.sin(t), "time_s": t,
                              "human_force_n[0]": 4.0 if 0.1 <= t < 0.2 else 0.0}],
            "tandem/human_wrench": [{"force_n[0]": 4.0 if 0.1 <= t < 0.2 else 0.0}],
            "tandem/reference": [{"position_m[0]": 0.5 * t, "position_m[2]": t + 0.01, "phase": 2}],
            "tandem/setpoint": [{"attitude_des_rad[0]": 0.01, "kv_hat[0]": 2.0, "kv_hat[1]": 2.0,
                                 "kv_hat[2]": 2.0 + t}],
            "tandem/wrench_cmd": [{"thrust_n": 30.0 + t, "moment_nm[0]": 0.1}],
            "tandem/allocation": [{"uav_id": u, "thrust_n": 15.0} for u in (1, 2)],
            "tandem/rotor_cmd": [{"uav_id": u, **{f"rotor_speed_radps[{j}]": 600.0 + j + u for j in range(4)}}
                                 for u in (1, 2)],
        }
        for topic, rows in samples.items():
            stamp = stamp0 + STAGE_DELAY_US[topic] * 1000
            for values in rows:
                data = cdr_encode(structs, topics[topic], {**common, "header.stamp_ns": stamp, **values})
                db.execute("INSERT INTO messages(topic_id, timestamp, data, source_timestamp) VALUES (?, ?, ?, ?)",
                           (ids[topic], stamp + 30_000, data, stamp))
    status = cdr_encode(structs, "tandem::FailsafeStatus", {
        "service": "agent-1", "header.step": 250, "t_s": 0.25, "input": "tandem/allocation",
        "from_mode": "normal", "to_mode": "emergency", "reason": "no sample for 50 periods"})
    db.execute("INSERT INTO messages(topic_id, timestamp, data, source_timestamp) VALUES (?, ?, ?, ?)",
               (ids["tandem/status"], base + 250_000_000, status, base + 250_000_000))
    columns = ["t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "phi_rad", "theta_rad",
               "psi_rad", "p_radps", "q_radps", "r_radps", "x_ref_m", "y_ref_m", "z_ref_m", "phi_des_rad",
               "theta_des_rad", "psi_des_rad", "u_th_n", "u_m1_nm", "u_m2_nm", "u_m3_nm", "fh_x_n",
               "fh_y_n", "fh_z_n", "kv1", "kv2", "kv3"] + [f"w_{u}_{j}_radps" for u in (1, 2)
                                                             for j in range(1, 5)]
    meta = {"tandem": {"dt_s": dt, "uav_count": 2, "trajectory_every_steps": every,
                       "rotor_speed_min_radps": 100.0, "rotor_speed_max_radps": 1000.0,
                       "trajectory_columns": columns, "mode": "lockstep", "vendor": "cyclonedds",
                       # What tandem-record-derive flies the flight record with.
                       "effective_parameters": (SOURCE_DIR / "config" / "default.yaml").read_text(),
                       "scenario": "name: recorded\nduration_s: 0.4\n"
                                   "takeoff: {altitude_m: 0.4, duration_s: 0.1}\n"}}
    db.execute("INSERT INTO metadata(metadata_version, metadata) VALUES (5, ?)", (json.dumps(meta),))
    db.commit()
    db.close()
    return path


class RecordingTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="tandem-plot-rec-")
        self.root = Path(self.tmp.name)
        self.path = write_recording(self.root / "flight.db3")
        (self.root / "summary.json").write_text(json.dumps(
            {"scenario": "recorded", "faults": [{"kind": "kill", "target": "agent-1", "t_s": 0.2}]}))

    def tearDown(self):
        self.tmp.cleanup()

    def test_recording_is_a_run_with_events_from_status_and_faults(self):
        run = load_run(self.path)
        self.assertIsNotNone(run.recording)
        self.assertEqual(len(run.t), 40)   # every 10th of 400 steps
        np.testing.assert_allclose(run.col("z_m"), np.arange(40) * 0.01)
        np.testing.assert_allclose(run.col("w_2_3_radps"), 604.0)
        # the true human force, which the state carries
        self.assertEqual(float(run.col("fh_x_n")[15]), 4.0)
        self.assertEqual(float(run.col("fh_x_n")[25]), 0.0)
        events, warnings = events_from_summary(run.summary)
        self.assertEqual(warnings, [])
        self.assertEqual([(e.kind, e.t_s) for e in events], [("fault", 0.2), ("failsafe", 0.25)])
        self.assertIn("agent-1: normal\u2192emergency", events[1].label)

    def test_latency_histograms_per_hop(self):
        run = load_run(self.path)
        from tandem_plot.latency import hop_latencies_us
        hops = dict(hop_latencies_us(run.recording))
        expected = {"force-bridge": 40, "admittance": 60, "position-ctrl": 80, "attitude-ctrl": 70,
                    "allocator": 50, "agents": 120, "whole chain": 420, "recorder": 30}
        for word, value in expected.items():
            (label,) = [h for h in hops if word in h]
            n = 800 if word in ("allocator", "agents") else 400
            if word == "recorder":
                n = 400 * (1 + 1 + 1 + 1 + 1 + 2 + 2)
            self.assertEqual(hops[label].size, n, label)
            np.testing.assert_allclose(hops[label], value, err_msg=label)
        fig = latency(run, Context(title="t", decor=TimeDecor(t_range=(0.0, 0.39))))
        visible = [ax for ax in fig.axes if ax.get_visible()]
        self.assertEqual(len(visible), len(hops))
        for ax in visible:
            self.assertGreater(len(ax.patches), 0, ax.get_title())   # the histogram bars

    def test_command_line_writes_every_figure_with_markers(self):
        out = self.root / "figs"
        proc = run_plot("--recording", self.path, "--out", out, "--dpi", "40")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        for name in FIGURE_FILES + ["latency.png"]:
            self.assertTrue((out / name).is_file(), f"{name} not written")
            png_info(out / name)
        run = load_run(self.path)
        events, _ = events_from_summary(run.summary)
        decor = TimeDecor(t_range=(0.0, 0.39), events=events)
        fig = fig5_states(run, Context(title="t", decor=decor))
        for ax in fig.axes:
            xs = [float(np.asarray(ln.get_xdata(), float)[0]) for ln in ax.get_lines()
                  if len(ln.get_xdata()) == 2]
            self.assertIn(0.2, xs)
            self.assertIn(0.25, xs)

    def test_latency_needs_a_recording_and_bad_recordings_are_named(self):
        run = write_run(self.root / "run", summary=SUMMARY)
        proc = run_plot(run, "--only", "latency")
        self.assertEqual(proc.returncode, 2)
        self.assertIn("needs a recording", proc.stderr)
        bad = self.root / "bad.db3"
        bad.write_bytes(b"SQLite format 3\x00" + b"\x00" * 200)
        proc = run_plot("--recording", bad)
        self.assertEqual(proc.returncode, 2, proc.stderr)
        self.assertNotIn("Traceback", proc.stderr)
        self.assertIn(str(bad), proc.stderr)
        proc = run_plot("--recording", self.root / "summary.json")
        self.assertEqual(proc.returncode, 2)
        self.assertIn("not a recognised run", proc.stderr)


if __name__ == "__main__":
    unittest.main()
