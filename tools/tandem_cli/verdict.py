"""Is a faulted flight safe? One function, verdict(), for every run of a fault campaign:
in-process (tandem-sim) and distributed (tandem run) cells alike, from the run's
summary.json, trajectory.csv and exit code.

A run is safe iff all of these hold (docs/failsafe.md, "Fault campaign"):

  (a) no crash: the tilt stays <= MAX_TILT_DEG over the whole flight; the payload does not
      touch the ground before the landing phase, unless a failsafe is landing it; every
      touchdown is at <= MAX_TOUCHDOWN_MPS; the flight log saw no crash; no value of the
      trajectory is NaN or infinite;
  (b) no fly-away: while a failsafe flies (trajectory `control_mode` != 0, or a failsafe
      transition in summary.json `failsafe_events` not yet handed back), the payload stays
      within MAX_DEVIATION_M horizontally of the path the person guides if that failsafe
      follows the person (FOLLOWING: the fault-free flight of the same scenario, the
      `baseline`, at the same time, while airborne), else of where it engaged, and never
      climbs more than MAX_DEVIATION_M above where it engaged (or the baseline, if higher);
      while none flies, the position error from the reference (airborne, from the
      interactive phase on) stays <= MAX_ERROR_M;
  (c) the run ended normally: exit code 0, summary `diverged` false, `end.reason`
      "completed" when given, and every step flown (the trajectory reaches the scenario's
      end).

Pure functions of plain data, so that tests can feed synthetic flights."""

import csv
import math

from . import idl

MAX_TILT_DEG = 30.0
MAX_TOUCHDOWN_MPS = 0.5
MAX_DEVIATION_M = 1.0
MAX_ERROR_M = 1.0
GROUND_Z_M = 0.005  # at or below: on the ground (the plant rests the payload at z = 0)
AIRBORNE_Z_M = 0.05  # above: has taken off
# Mission phases (idl/tandem/common.idl, MissionPhase).
PHASE_INTERACTIVE = idl.value("MissionPhase", "interactive")
PHASE_LANDING = idl.value("MissionPhase", "landing")
# The last trajectory row may be up to one 100 Hz row before the end.
END_TOLERANCE_S = 0.02
# Failsafe states that follow the person (docs/failsafe.md): the agents' local controller
# (engaged, and handing back), the position controller's coast and its landing around a lost
# UAV, and the admittance reading the sensors itself. The others hold.
# The names are the IDL's FailsafeMode, checked against it.
FOLLOWING = idl.names("FailsafeMode", "emergency", "ready", "handback", "follow-person", "read-sensors",
                      "land-lost-uav")
# Failsafe states that fly no path of their own: the plant's hold-command keeps a lost agent's
# rotors at their last command; the path is that of the stage that answers it (land-lost-uav).
PATH_NEUTRAL = idl.names("FailsafeMode", "hold-command")
NORMAL = idl.names("FailsafeMode", "normal")

REQUIRED = ("t_s", "x_m", "y_m", "z_m", "vz_mps", "phi_rad", "theta_rad", "x_ref_m", "y_ref_m",
            "z_ref_m", "phase", "control_mode")
# Criteria, in the order they are reported.
CRITERIA = ("finite", "tilt", "ground-contact", "touchdown", "crashed", "fly-away",
            "tracking", "exit-code", "diverged", "ended", "steps")


def read_trajectory(path):
    """trajectory.csv as {column: [float]}, a value that is not a number as NaN."""
    with open(path, encoding="utf-8", newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader, None) or []
        columns = {name: [] for name in header}
        for row in reader:
            for name, text in zip(header, row):
                try:
                    columns[name].append(float(text))
                except ValueError:
                    columns[name].append(math.nan)
            for name in header[len(row):]:
                columns[name].append(math.nan)
    return columns


def _finite(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number(value):
    return float(value) if _finite(value) else None


def failsafe_periods(summary):
    """Each failsafe of summary `failsafe_events` as (start t_s, end t_s, state): from a
    service's transition to anything but "normal" until its next transition (to the next
    state, or back to "normal"); open-ended if none follows."""
    events = sorted((e for e in (summary.get("failsafe_events") or [])
                     if isinstance(e, dict) and _finite(e.get("t_s"))), key=lambda e: e["t_s"])
    current, periods = {}, []
    for event in events:
        service, state = str(event.get("service", "?")), str(event.get("to", ""))
        if service in current:
            start, previous = current.pop(service)
            periods.append((start, event["t_s"], previous))
        if state not in NORMAL:
            current[service] = (event["t_s"], state)
    periods += [(start, math.inf, state) for start, state in current.values()]
    return periods


def following_interval(columns, summary, first, last):
    """True if every failsafe flying during rows first..last follows the person: each
    failsafe period of summary `failsafe_events` that overlaps that time (also one that began
    before it) is in a FOLLOWING state, and there is at least one (a PATH_NEUTRAL state
    neither follows nor holds)."""
    t = columns["t_s"]
    start, end = t[first], t[last]
    # A period that began up to one row before the span opens it (the row after a transition).
    states = [state for (a, b, state) in failsafe_periods(summary)
              if a <= end and b >= start - END_TOLERANCE_S and state not in PATH_NEUTRAL]
    return bool(states) and all(state in FOLLOWING for state in states)


def baseline_rows(baseline):
    """{round(t_s * 1000): row index} of the baseline's trajectory (None: no baseline)."""
    if not baseline or "t_s" not in baseline:
        return None
    return {round(ti * 1000.0): i for i, ti in enumerate(baseline["t_s"]) if math.isfinite(ti)}


def failsafe_intervals(columns, summary):
    """The sample indices where a failsafe flies: control_mode != 0, or a failsafe
    transition of summary `failsafe_events` (to anything but "normal") until the same
    service's next transition back to "normal". A list of (first, last) index pairs."""
    t = columns["t_s"]
    mode = columns["control_mode"]
    active = [(_finite(m) and m != 0) for m in mode]
    events = [e for e in (summary.get("failsafe_events") or [])
              if isinstance(e, dict) and _finite(e.get("t_s"))]
    events.sort(key=lambda e: e["t_s"])
    open_since = {}  # service -> t_s its failsafe engaged
    spans = []
    for event in events:
        service = str(event.get("service", "?"))
        if str(event.get("to", "")) in NORMAL:
            if service in open_since:
                spans.append((open_since.pop(service), event["t_s"]))
        else:
            open_since.setdefault(service, event["t_s"])
    spans += [(start, math.inf) for start in open_since.values()]
    for start, end in spans:
        for i, ti in enumerate(t):
            if _finite(ti) and start <= ti < end:
                active[i] = True
    intervals, first = [], None
    for i, on in enumerate(active):
        if on and first is None:
            first = i
        if not on and first is not None:
            intervals.append((first, i - 1))
            first = None
    if first is not None:
        intervals.append((first, len(active) - 1))
    return intervals, active


def verdict(summary, columns, exit_code, duration_s, baseline=None):
    """{"safe": bool, "failed": [criterion: reason], "figures": {...}} of one run.

    summary: summary.json as a dict ({} if missing); columns: trajectory.csv as from
    read_trajectory() (None if missing); exit_code: the run's (None: unknown, which fails);
    duration_s: the scenario's duration; baseline: the trajectory of the same scenario
    flown without a fault (the path the person guides), or None — then every failsafe is
    judged by where it engaged."""
    summary = summary if isinstance(summary, dict) else {}
    failed = {}
    figures = {"max_tilt_deg": None, "touchdown_speed_mps": None, "max_deviation_m": None,
               "max_error_m": None, "failsafe_engaged_t_s": None}

    def fail(criterion, reason):
        failed.setdefault(criterion, reason)

    # (c) the run itself.
    if exit_code != 0:
        fail("exit-code", f"the run exited with code {exit_code}")
    if summary.get("diverged") is not False:
        fail("diverged", "summary.json says diverged" if summary.get("diverged")
             else "summary.json has no diverged: false")
    end = summary.get("end")
    if isinstance(end, dict) and end.get("reason") not in (None, "completed"):
        fail("ended", f"the run ended: {end.get('reason')}")
    if summary.get("crashed") is True:
        fail("crashed", "the flight log recorded a crash (tilt > 60 deg or a fast impact)")

    if not columns or any(name not in columns for name in REQUIRED) or not columns["t_s"]:
        missing = [name for name in REQUIRED if not columns or name not in columns]
        fail("steps", "no trajectory" if not columns else
             f"trajectory.csv lacks {', '.join(missing)}" if missing else "trajectory.csv is empty")
        return _result(failed, figures)

    t = columns["t_s"]
    n = len(t)
    # NaN or infinity anywhere in the flight record makes the flight unjudgeable: unsafe.
    for name, values in columns.items():
        bad = next((i for i, v in enumerate(values) if not math.isfinite(v)), None)
        if bad is not None:
            at = t[bad] if math.isfinite(t[bad]) else bad * 0.01
            fail("finite", f"{name} is {values[bad]} at t = {at:.2f} s")
            break
    last_t = max((v for v in t if math.isfinite(v)), default=-math.inf)
    if last_t < duration_s - END_TOLERANCE_S:
        fail("steps", f"the trajectory ends at t = {last_t:.2f} s of {duration_s:g} s")
    timing = summary.get("timing")  # tandem-sim: the mode as text; the plant: a mapping
    steps = summary.get("steps")
    rate = timing.get("rate_hz") if isinstance(timing, dict) else None
    if _finite(steps) and _finite(rate) and steps < round(duration_s * rate):
        fail("steps", f"{int(steps)} steps flown of {round(duration_s * rate)}")

    x, y, z = columns["x_m"], columns["y_m"], columns["z_m"]
    vz, phase, mode = columns["vz_mps"], columns["phase"], columns["control_mode"]

    # (a) tilt, from the rows and from the summary (which sees every step).
    tilts = [math.degrees(math.acos(max(-1.0, min(1.0, math.cos(p) * math.cos(q)))))
             for p, q in zip(columns["phi_rad"], columns["theta_rad"])
             if math.isfinite(p) and math.isfinite(q)]
    max_tilt = max(tilts + ([summary["max_tilt_deg"]] if _finite(summary.get("max_tilt_deg"))
                            else []), default=None)
    figures["max_tilt_deg"] = max_tilt
    if max_tilt is not None and max_tilt > MAX_TILT_DEG:
        fail("tilt", f"max tilt {max_tilt:.1f} deg > {MAX_TILT_DEG:g} deg")

    intervals, active = failsafe_intervals(columns, summary)

    # (a) ground contact and touchdowns.
    airborne, touchdowns = False, []
    for i in range(n):
        if not math.isfinite(z[i]):
            continue
        on_ground = z[i] <= GROUND_Z_M
        if not airborne:
            airborne = z[i] > AIRBORNE_Z_M
            continue
        if on_ground and i > 0 and math.isfinite(z[i - 1]) and z[i - 1] > GROUND_Z_M:
            touchdowns.append(max(0.0, -vz[i - 1]) if math.isfinite(vz[i - 1]) else math.nan)
            landing = math.isfinite(phase[i]) and phase[i] >= PHASE_LANDING
            if not landing and not active[i] and not active[i - 1]:
                fail("ground-contact", f"ground contact at t = {t[i]:.2f} s in phase "
                     f"{phase[i]:g}, before the landing phase, without a failsafe")
    speeds = [s for s in touchdowns if math.isfinite(s)]
    if _finite(summary.get("touchdown_speed_mps")):
        speeds.append(summary["touchdown_speed_mps"])
    figures["touchdown_speed_mps"] = max(speeds, default=None)
    if speeds and max(speeds) > MAX_TOUCHDOWN_MPS:
        fail("touchdown", f"touchdown at {max(speeds):.2f} m/s > {MAX_TOUCHDOWN_MPS:g} m/s")

    # (b) fly-away under a failsafe: the distance from the person's path (a failsafe that
    # follows the person) or from where it engaged (one that holds).
    deviation = None
    rows = baseline_rows(baseline)
    for first, last in intervals:
        x0, y0, z0 = x[first], y[first], z[first]
        if figures["failsafe_engaged_t_s"] is None:
            figures["failsafe_engaged_t_s"] = t[first]
        follows = rows is not None and following_interval(columns, summary, first, last)
        for i in range(first, last + 1):
            if follows:
                j = rows.get(round(t[i] * 1000.0)) if math.isfinite(t[i]) else None
                if j is None:
                    fail("fly-away", f"the baseline has no row at t = {t[i]:.2f} s to judge "
                         f"the failsafe that follows the person")
                    break
                if not z[i] > AIRBORNE_Z_M:
                    continue   # landed: nobody guides a vehicle on the ground
                horizontal = math.hypot(x[i] - baseline["x_m"][j], y[i] - baseline["y_m"][j])
                climb = z[i] - max(z0, baseline["z_m"][j])
                where = (f"the path the person guides (the fault-free flight; the failsafe "
                         f"engaged at t = {t[first]:.2f} s)")
            else:
                horizontal = math.hypot(x[i] - x0, y[i] - y0)
                climb = z[i] - z0
                where = f"where the failsafe engaged (t = {t[first]:.2f} s)"
            worst = max(horizontal, climb)
            if not math.isfinite(worst):
                if follows:
                    fail("fly-away", f"no finite distance from the baseline at t = {t[i]:.2f} s")
                continue
            deviation = worst if deviation is None else max(deviation, worst)
            if horizontal > MAX_DEVIATION_M:
                fail("fly-away", f"{horizontal:.2f} m horizontally from {where} at "
                     f"t = {t[i]:.2f} s")
            if climb > MAX_DEVIATION_M:
                fail("fly-away", f"{climb:.2f} m above where the failsafe engaged "
                     f"(t = {t[first]:.2f} s) at t = {t[i]:.2f} s")
    figures["max_deviation_m"] = deviation

    # (b) tracking without a failsafe.
    error = None
    for i in range(n):
        if active[i] or not math.isfinite(phase[i]) or phase[i] < PHASE_INTERACTIVE:
            continue
        if not math.isfinite(z[i]) or z[i] <= GROUND_Z_M:
            continue
        e = math.dist((x[i], y[i], z[i]),
                      (columns["x_ref_m"][i], columns["y_ref_m"][i], columns["z_ref_m"][i]))
        if math.isfinite(e):
            error = e if error is None else max(error, e)
            if e > MAX_ERROR_M:
                fail("tracking", f"position error {e:.2f} m > {MAX_ERROR_M:g} m at "
                     f"t = {t[i]:.2f} s without a failsafe")
    figures["max_error_m"] = error
    return _result(failed, figures)


def _result(failed, figures):
    ordered = [f"{name}: {failed[name]}" for name in CRITERIA if name in failed]
    return {"safe": not failed, "verdict": "safe" if not failed else "unsafe",
            "failed": [name for name in CRITERIA if name in failed], "reasons": ordered,
            "figures": figures}


def score(figures):
    """The worst figure relative to its limit (>= 1: at or beyond a limit), for ranking
    cells and colouring the heat map; None when nothing was measured."""
    parts = [(figures.get("max_tilt_deg"), MAX_TILT_DEG),
             (figures.get("touchdown_speed_mps"), MAX_TOUCHDOWN_MPS),
             (figures.get("max_deviation_m"), MAX_DEVIATION_M),
             (figures.get("max_error_m"), MAX_ERROR_M)]
    values = [value / limit for value, limit in parts if _finite(value)]
    return max(values) if values else None
