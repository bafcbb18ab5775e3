"""tandem record info|export: read a recording made by tandem-recorder (`tandem run --record`)."""

import csv
import json
import os
import sys

from . import recording
from .command import Subcommand
from .errors import UsageError

DESCRIPTION = """\
Read a recording made by the recorder (`tandem run --record FILE`, docs/recording.md): SQLite
in rosbag2's layout, one CDR sample per row with its receive time.

  tandem record info FILE [--json]      topics, types, counts, duration, rates
  tandem record export FILE --csv DIR   one CSV per topic (decoded fields), plus the flight
                                        record by the plant's own code: DIR/trajectory.csv
                                        and DIR/summary.json (tandem-record-derive)

Exit codes: 0 done, 1 the file is not a readable recording, 2 usage error."""


def configure(parser):
    actions = parser.add_subparsers(dest="action", metavar="ACTION")
    info = actions.add_parser("info", help="what a recording holds")
    info.add_argument("file", metavar="FILE")
    info.add_argument("--json", action="store_true", help="print JSON instead of a table")
    export = actions.add_parser("export", help="decode a recording into CSV files")
    export.add_argument("file", metavar="FILE")
    export.add_argument("--csv", metavar="DIR", required=True, help="output directory")


def run(args):
    if args.action is None:
        raise UsageError("expected an action: info FILE or export FILE --csv DIR")
    rec = recording.Recording(args.file)
    try:
        return info(rec, args) if args.action == "info" else export(rec, args.csv)
    except BrokenPipeError:
        # `tandem record info FILE | head`: the reader has what it wanted.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def describe(rec):
    stats = rec.stats()
    topics = []
    first = min((s[1] for s in stats.values()), default=None)
    last = max((s[2] for s in stats.values()), default=None)
    for t in rec.topics:
        count, t0, t1 = stats.get(t.id, (0, None, None))
        span = (t1 - t0) / 1e9 if count > 1 else 0.0
        topics.append({"name": t.name, "type": t.type, "count": count,
                       "rate_hz": (count - 1) / span if span > 0 else None})
    meta = rec.tandem
    return {"file": os.path.abspath(rec.path), "complete": rec.complete,
            "vendor": meta.get("vendor"), "mode": meta.get("mode"),
            "start_ns": first, "duration_s": (last - first) / 1e9 if first is not None else 0.0,
            "messages": sum(t["count"] for t in topics), "topics": topics}


def info(rec, args):
    d = describe(rec)
    if args.json:
        print(json.dumps(d, indent=2))
        return 0
    print(f"file:      {d['file']}")
    print(f"recorded:  {d['mode'] or '?'} run, recorder on {d['vendor'] or '?'}"
          + ("" if d["complete"] else "  (not closed by the recorder: no metadata)"))
    print(f"duration:  {d['duration_s']:.3f} s (receive times)")
    print(f"messages:  {d['messages']}")
    print()
    width = max([len(t["name"]) for t in d["topics"]] + [5])
    type_width = max([len(t["type"]) for t in d["topics"]] + [4])
    print(f"{'TOPIC'.ljust(width)}  {'TYPE'.ljust(type_width)}  {'COUNT':>8}  {'RATE (Hz)':>10}")
    for t in d["topics"]:
        rate = f"{t['rate_hz']:.1f}" if t["rate_hz"] else "-"
        print(f"{t['name'].ljust(width)}  {t['type'].ljust(type_width)}  {t['count']:>8}  "
              f"{rate:>10}")
    return 0


def _format(value):
    # %.17g as in the plant's trajectory.csv: the exact doubles, the same text for the same value
    if isinstance(value, float):
        return "%.17g" % value
    if isinstance(value, bool):
        return "1" if value else "0"
    return str(value)


def _write_csv(path, columns, rows):
    with open(path, "w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_format(v) for v in row])


def _rows(path):
    with open(path) as f:
        return sum(1 for _ in f) - 1


def export(rec, out_dir):
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as error:
        raise UsageError(f"--csv {out_dir!r}: cannot create it: {error.strerror}") from None
    written = []
    for t in rec.topics:
        if t.serialization_format != "cdr":
            continue   # a derived JSON channel (the 3D scene, /scene and /tf): for Foxglove, not a table
        columns, rows = rec.table(t.name)
        if not rows:
            continue
        path = os.path.join(out_dir, t.name.replace("tandem/", "").replace("/", "_") + ".csv")
        _write_csv(path, columns, rows)
        written.append((path, len(rows)))
    if rec.topic("tandem/state") and rec.tandem:
        # The flight record by the plant's own code (tandem-record-derive).
        recording.derive(rec, out_dir)
        trajectory = os.path.join(out_dir, "trajectory.csv")
        written.append((trajectory, _rows(trajectory)))
    for path, count in written:
        print(f"{path}: {count} rows")
    return 0


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
