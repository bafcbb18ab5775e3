"""Data sources: everything that turns a path on disk into a RunData.

A source is a (name, matches, load) triple in SOURCES. load_run() picks the first source whose
matches(path) is true: a run directory (trajectory.csv plus an optional summary.json) as
written by tandem-sim and by the distributed system, or a recording of the recorder (SQLite,
docs/recording.md), decoded by tools/tandem_cli/recording.py into the same columns.
"""
from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

TRAJECTORY_FILE = "trajectory.csv"
SUMMARY_FILE = "summary.json"

ROTOR_COLUMN = re.compile(r"^w_(\d+)_(\d+)_radps$")


class PlotInputError(Exception):
    """A problem with the user's input (missing file, missing column, malformed value).

    The command line prints the message and exits with status 2, without a traceback."""


@dataclass
class RunData:
    """One run, independent of where it was read from.

    columns: time series sampled at the instants of columns["t_s"], each a float array (NaN
             where a value was empty);
    summary: the run summary (summary.json), {} when there is none;
    source:  a human-readable name of where the time series came from, used in messages;
    name:    a short name of the run (the default figure title);
    default_out: where figures go when no --out is given.
    """

    columns: dict[str, np.ndarray]
    summary: dict = field(default_factory=dict)
    source: str = "run"
    name: str = "run"
    default_out: Path = Path("figures")
    recording: object = None  # tandem_cli.recording.Recording when read from a recording

    def has(self, name: str) -> bool:
        return name in self.columns

    def col(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise PlotInputError(f"{self.source}: missing column '{name}'") from None

    def require(self, names: list[str], purpose: str) -> None:
        missing = [n for n in names if n not in self.columns]
        if missing:
            listed = ", ".join(f"'{n}'" for n in missing)
            plural = "s" if len(missing) > 1 else ""
            raise PlotInputError(f"{self.source}: missing column{plural} {listed} (needed for {purpose})")

    @property
    def t(self) -> np.ndarray:
        return self.col("t_s")

    def rotor_columns(self) -> list[tuple[int, int, str]]:
        """(uav, rotor, column name) of every w_<uav>_<rotor>_radps column, sorted."""
        found = []
        for name in self.columns:
            m = ROTOR_COLUMN.match(name)
            if m:
                found.append((int(m.group(1)), int(m.group(2)), name))
        return sorted(found)

    def rotor_limits(self) -> tuple[float, float] | None:
        """Rotor speed limits [min, max] in rad/s from the summary, None when it does not say.

        Accepted forms: "rotor_limits_radps": [min, max]; "rotor": {"speed_min_radps",
        "speed_max_radps"}; the same "rotor" object under "vehicle" or "params" -> "vehicle"."""
        s = self.summary
        if isinstance(s.get("rotor_limits_radps"), list) and len(s["rotor_limits_radps"]) == 2:
            return _limits(s["rotor_limits_radps"][0], s["rotor_limits_radps"][1])
        for holder in (s, s.get("vehicle"), (s.get("params") or {}).get("vehicle")
                       if isinstance(s.get("params"), dict) else None):
            if isinstance(holder, dict) and isinstance(holder.get("rotor"), dict):
                rotor = holder["rotor"]
                if "speed_min_radps" in rotor and "speed_max_radps" in rotor:
                    return _limits(rotor["speed_min_radps"], rotor["speed_max_radps"])
        return None


def _limits(lo, hi) -> tuple[float, float] | None:
    try:
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        return None
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) and hi > lo else None


# --------------------------------------------------------------------------------------------
# CSV time series


def read_time_series_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a CSV with a header row of column names and numeric rows.

    Empty fields and 'nan' become NaN. Unknown columns are kept (callers ignore what they do
    not use). Raises PlotInputError naming the file, line and column of any malformed value."""
    try:
        handle = open(path, newline="", encoding="utf-8")
    except FileNotFoundError:
        raise PlotInputError(f"{path}: not found (expected the trajectory CSV of a Tandem run)") from None
    except OSError as exc:
        raise PlotInputError(f"{path}: cannot be read ({exc.strerror})") from None
    with handle:
        reader = csv.reader(handle)
        try:
            header = next(reader, None)
            if header is None:
                raise PlotInputError(f"{path}: empty file (expected a header row of column names)")
            names = [h.strip() for h in header]
            if any(not n for n in names):
                raise PlotInputError(f"{path}: header row has an empty column name")
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise PlotInputError(f"{path}: duplicate column name(s) {', '.join(dup)} in the header")
            rows: list[list[float]] = []
            for row in reader:
                if not row or all(not cell.strip() for cell in row):
                    continue
                if len(row) != len(names):
                    raise PlotInputError(
                        f"{path}:{reader.line_num}: {len(row)} fields, expected {len(names)} "
                        f"(one per header column)")
                values = []
                for name, cell in zip(names, row):
                    cell = cell.strip()
                    if not cell:
                        values.append(math.nan)
                        continue
                    try:
                        values.append(float(cell))
                    except ValueError:
                        raise PlotInputError(
                            f"{path}:{reader.line_num}: column '{name}' has '{cell}', expected a number"
                        ) from None
                rows.append(values)
        except csv.Error as exc:
            raise PlotInputError(f"{path}:{reader.line_num}: malformed CSV ({exc})") from None
        except UnicodeDecodeError:
            raise PlotInputError(f"{path}: not a text CSV file (expected UTF-8 text)") from None
    if not rows:
        raise PlotInputError(f"{path}: no data rows after the header")
    table = np.asarray(rows, dtype=float)
    return {name: table[:, i] for i, name in enumerate(names)}


def read_summary(path: Path) -> dict:
    """summary.json as a dict; {} when the file does not exist."""
    if not path.exists():
        return {}
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlotInputError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        summary = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PlotInputError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(summary, dict):
        raise PlotInputError(f"{path}: expected a JSON object at the top level")
    return summary


def check_time(columns: dict[str, np.ndarray], source: str) -> None:
    if "t_s" not in columns:
        raise PlotInputError(f"{source}: missing column 't_s' (the time axis)")
    t = columns["t_s"]
    if len(t) < 2:
        raise PlotInputError(f"{source}: only {len(t)} sample(s), at least 2 are needed to plot")
    if not np.all(np.isfinite(t)):
        raise PlotInputError(f"{source}: column 't_s' has empty or non-finite values")
    if np.any(np.diff(t) < 0):
        raise PlotInputError(f"{source}: column 't_s' decreases somewhere (expected time in increasing order)")


# --------------------------------------------------------------------------------------------
# Sources


def load_run_directory(path: Path) -> RunData:
    csv_path = path / TRAJECTORY_FILE
    columns = read_time_series_csv(csv_path)
    check_time(columns, str(csv_path))
    summary = read_summary(path / SUMMARY_FILE)
    return RunData(columns=columns, summary=summary, source=str(csv_path),
                   name=path.resolve().name, default_out=path / "figures")


SQLITE_MAGIC = b"SQLite format 3\x00"
MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_recording(path: Path) -> bool:
    """An MCAP or rosbag2-SQLite recording, by its first bytes."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(16)
    except OSError:
        return False
    return head == SQLITE_MAGIC or head.startswith(MCAP_MAGIC)


def load_recording(path: Path) -> RunData:
    """The plant's trajectory derived from the recording by the plant's own code
    (tandem_cli.recording.derive: tandem-record-derive), the true human force included (the
    state carries it). Failsafe events come from the recorded tandem/status samples, faults
    from summary.json beside the recording when there is one."""
    from tandem_cli import recording as rec_module  # tools/ is on sys.path (tools/plot)
    from tandem_cli.errors import TandemError

    try:
        rec = rec_module.Recording(str(path))
        names, rows = rec_module.trajectory(rec)
        status_names, statuses = rec.table("tandem/status")
    except TandemError as exc:
        raise PlotInputError(str(exc)) from None
    if not rows:
        raise PlotInputError(f"{path}: no step with a recorded state; nothing to plot")
    table = np.asarray(rows, dtype=float)
    columns = {name: table[:, i] for i, name in enumerate(names)}
    check_time(columns, str(path))
    summary = read_summary(path.parent / SUMMARY_FILE)
    if status_names:
        field = {n: status_names.index(n) for n in ("t_s", "service", "from_mode", "to_mode",
                                                     "input", "reason")}
        summary["failsafe_events"] = [
            {"t_s": r[field["t_s"]], "service": r[field["service"]],
             "from": r[field["from_mode"]], "to": r[field["to_mode"]],
             "reason": f"{r[field['input']]}: {r[field['reason']]}"} for r in statuses]
    summary.setdefault("rotor_limits_radps", [rec.tandem.get("rotor_speed_min_radps"),
                                              rec.tandem.get("rotor_speed_max_radps")])
    return RunData(columns=columns, summary=summary, source=str(path), name=path.stem,
                   default_out=path.parent / "figures", recording=rec)


@dataclass(frozen=True)
class Source:
    name: str
    matches: Callable[[Path], bool]
    load: Callable[[Path], RunData]


SOURCES: list[Source] = [
    Source("run directory containing trajectory.csv", Path.is_dir, load_run_directory),
    Source("recording (SQLite) of tandem-recorder", is_recording, load_recording),
]


def load_run(path: str | Path) -> RunData:
    """Read a run from any known source (see SOURCES)."""
    p = Path(path)
    expected = " or ".join(s.name for s in SOURCES)
    if not p.exists():
        raise PlotInputError(f"{p}: no such file or directory (expected a {expected})")
    for source in SOURCES:
        if source.matches(p):
            return source.load(p)
    raise PlotInputError(f"{p}: not a recognised run (expected a {expected})")
