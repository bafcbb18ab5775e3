"""What the injected faults did: the `faults` key of summary.json and the end table.

The table pairs each fault with the first failsafe transition the plant recorded after it
(summary.json `failsafe_events`: [{t_s, step, service, input, from, to, reason}]), so that a run shows
how long detection took. Kept apart from the firing logic so that it can grow (recovery
times, per-service columns) without touching the runner."""

import json
import math
import os

from . import recovery
from .report import format_table, write_json

SUMMARY_FILE = "summary.json"
FALLBACK_FILE = "faults.json"


def read_summary(out_dir):
    """The plant's summary.json as a dict; {} when absent; None when it is not a JSON object."""
    path = os.path.join(out_dir, SUMMARY_FILE)
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except FileNotFoundError:
        return {}
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def merge_summary(out_dir, records, plan=None):
    """Set summary.json `faults` (creating the file if the plant wrote none). A summary that
    is not a JSON object is the plant's to fix, not ours to overwrite: the faults then go to
    faults.json. Returns (the path written, the summary as read).

    plan (the run's launch plan) gives the control period and the stale threshold for
    `last_answered_step`; without it the defaults of config/default.yaml apply."""
    summary = read_summary(out_dir)
    if summary is None:
        path = os.path.join(out_dir, FALLBACK_FILE)
        write_json(path, {"faults": records})
        return path, {}
    # Recovery, per fault and for the first fault that took effect (summary `recovered_s`).
    rows = recovery.read_rows(out_dir)
    dt_s, stale_periods = failsafe_timing(plan)
    events = _failsafe_events(summary) or []
    records = [{**record, "recovered_s": recovery.recovered_after(rows, _reference(record)),
                **detection(record, events, dt_s, stale_periods)}
               for record in records]
    effective = [r for r in records if _reference(r) is not None]
    first = min(effective, key=_reference) if effective else None
    summary = {**summary, "faults": records,
               "recovered_s": first["recovered_s"] if first else None}
    path = os.path.join(out_dir, SUMMARY_FILE)
    write_json(path, summary)
    return path, summary


def detection(record, events, dt_s, stale_periods):
    """The fault's timing in the form tandem-sim's summary gives it (docs/runner.md):
    requested_t_s; effective_t_s (when the runner fired it, or for the bus kinds the
    requested time: the bus layer applies them by step); detected_t_s, the first failsafe
    transition at or after it, and detection_latency_s; last_answered_step, for a process
    fault that was detected: the step the stale rule implies (the consumer declares an input
    lost when its newest sample is stale_after_periods steps old), null otherwise. The plant
    does not record the last sample of each topic, so this is derived, not measured."""
    effective = _reference(record)
    detected = None
    if effective is not None:
        detected = next((_number(e["t_s"]) for e in events if _number(e["t_s"]) >= effective),
                        None)
    last_step = None
    if detected is not None and record.get("kind") in ("kill", "stop", "restart") and dt_s:
        last_step = max(0, round(detected / dt_s) - stale_periods)
    return {"requested_t_s": record.get("t_s"), "effective_t_s": effective,
            "detected_t_s": detected,
            "detection_latency_s": (None if detected is None or effective is None
                                    else round(detected - effective, 6)),
            "last_answered_step": last_step}


def failsafe_timing(plan=None):
    """(control period in s, stale_after_periods) of a run: its parameter file and --set
    overrides (from the plan's services), else the repository's defaults."""
    rate_hz, stale = 1000.0, 3
    params_path, overrides = None, []
    if plan is not None and plan.services:
        spec = plan.services[0]
        params_path = spec.env.get("TANDEM_PARAMS")
        argv = list(spec.argv)
        overrides = [argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--set"]
    try:
        import yaml
        from . import paths
        with open(params_path or paths.default_params(), encoding="utf-8") as handle:
            params = yaml.safe_load(handle) or {}
        control = params.get("control") or {}
        rate_hz = float(control.get("rate_hz", rate_hz))
        stale = int((control.get("failsafe") or {}).get("stale_after_periods", stale))
    except (OSError, ValueError, TypeError, AttributeError, ImportError):
        pass
    for pair in overrides:
        key, _, value = pair.partition("=")
        try:
            if key.strip() == "control.rate_hz":
                rate_hz = float(value)
            elif key.strip() == "control.failsafe.stale_after_periods":
                stale = int(value)
        except ValueError:
            pass
    return (1.0 / rate_hz if rate_hz > 0 else None), stale


def _number(value):
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _seconds(value):
    number = _number(value)
    return "-" if number is None else f"{number:.3f}"


def _failsafe_events(summary):
    events = summary.get("failsafe_events")
    if not isinstance(events, list):
        return None
    usable = [event for event in events
              if isinstance(event, dict) and _number(event.get("t_s")) is not None]
    return sorted(usable, key=lambda event: _number(event["t_s"]))


def _reference(record):
    """The sim time a fault took effect: when the runner fired it, or for the bus kinds
    (which the services apply themselves) the requested time."""
    if record.get("fired_t_s") is not None:
        return _number(record["fired_t_s"])
    if record.get("detail", "").startswith("passed"):
        return _number(record.get("t_s"))
    return None


def _fired_text(record):
    if record.get("fired_t_s") is not None:
        return _seconds(record["fired_t_s"])
    detail = record.get("detail", "")
    if detail.startswith("passed"):
        return "(bus)"
    if detail.startswith("skipped"):
        return "skipped"
    if record.get("wall_time") is not None:
        return "yes (no clock)"
    return "not fired"


def table(records, summary):
    """The end table of the injected faults, as text."""
    summary = summary or {}
    events = _failsafe_events(summary)
    headers = ["KIND", "TARGET", "T (s)", "FIRED AT (s)"]
    if events is not None:
        headers += ["FAILSAFE AT (s)", "SERVICE", "TO", "DELAY (s)"]
    recovered = [record.get("recovered_s") for record in records]
    per_fault = any(_number(value) is not None for value in recovered)
    if per_fault:
        headers.append("RECOVERED (s)")
    rows = []
    for index, record in enumerate(records):
        t_s = "now" if record.get("t_s") is None else _seconds(record["t_s"])
        row = [record.get("kind", "?"), record.get("target", "?"), t_s, _fired_text(record)]
        if events is not None:
            row += _first_failsafe(events, _reference(record))
        if per_fault:
            row.append(_seconds(recovered[index]))
        rows.append(row)
    return format_table(headers, rows)


def _first_failsafe(events, reference):
    if reference is None:
        return ["-", "-", "-", "-"]
    for event in events:
        t_s = _number(event["t_s"])
        if t_s >= reference:
            return [_seconds(t_s), str(event.get("service", "?")), str(event.get("to", "?")),
                    f"{t_s - reference:.3f}"]
    return ["none", "-", "-", "-"]
