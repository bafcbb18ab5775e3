"""Files and text the commands produce: processes.json, tables, the tail of a log."""

import json
import os

_PUBLIC_FIELDS = ("name", "host", "pid", "vendor", "dds_library", "dds_libraries_mapped", "scheduling", "command",
                  "exit_code", "signal", "restarts", "restart_policy", "log", "stopped_with")


def write_json(path, data):
    """Write JSON atomically, so a reader never sees half a file."""
    temporary = f"{path}.tmp{os.getpid()}"
    with open(temporary, "w", encoding="utf-8") as handle:
        json.dump(data, handle, indent=2)
        handle.write("\n")
    os.replace(temporary, path)


def write_processes(out_dir, records):
    write_json(os.path.join(out_dir, "processes.json"),
               [{key: record[key] for key in _PUBLIC_FIELDS} for record in records])


def scheduling_by_service(records):
    """summary.json `scheduling`: each service's scheduling as the kernel reported it (null for
    a service that never got as far as its middleware)."""
    return {record["name"]: record.get("scheduling") for record in records}


def last_line(path, max_bytes=65536):
    """The last non-empty line of a (log) file, or '' if there is none."""
    try:
        with open(path, "rb") as handle:
            handle.seek(max(0, os.path.getsize(path) - max_bytes))
            tail = handle.read().decode("utf-8", errors="replace")
    except OSError:
        return ""
    lines = [line.strip() for line in tail.splitlines() if line.strip()]
    return lines[-1] if lines else ""


def format_table(headers, rows):
    rows = [[str(cell) for cell in row] for row in rows]
    widths = [max(len(str(cell)) for cell in column) for column in zip(headers, *rows)]
    lines = ["  ".join(str(cell).ljust(width) for cell, width in zip(row, widths)).rstrip()
             for row in [headers, *rows]]
    return "\n".join(lines)


def exit_text(record):
    if record["signal"]:
        return record["signal"]
    return "-" if record["exit_code"] is None else str(record["exit_code"])


def summary_table(records):
    return format_table(("SERVICE", "PID", "VENDOR", "EXIT", "RESTARTS"),
                        [(r["name"], r["pid"] or "-", r["vendor"], exit_text(r), r["restarts"])
                         for r in records])
