"""What the injected faults did: the `faults` key of summary.json and the end table.

The table pairs each fault with the first failsafe transition the plant recorded after it
(summary.json `failsafe_events`: [{t_s, service, from, to, reason}]), so that a run shows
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


def merge_summary(out_dir, records):
    """Set summary.json `faults` (creating the file if the plant wrote none). A summary that
    is not a JSON object is the plant's to fix, not ours to overwrite: the faults then go to
    faults.json. Returns (the path written, the summary as read)."""
    summary = read_summary(out_dir)
    if summary is None:
        path = os.path.join(out_dir, FALLBACK_FILE)
        write_json(path, {"faults": records})
        return path, {}
    # Recovery, per fault and for the first fault that took effect (summary `recovered_s`).
    rows = recovery.read_rows(out_dir)
    records = [{**record, "recovered_s": recovery.recovered_after(rows, _reference(record))}
               for record in records]
    effective = [r for r in records if _reference(r) is not None]
    first = min(effective, key=_reference) if effective else None
    summary = {**summary, "faults": records,
               "recovered_s": first["recovered_s"] if first else None}
    path = os.path.join(out_dir, SUMMARY_FILE)
    write_json(path, summary)
    return path, summary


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
