"""What /proc says about a process: its mapped files, its start time, whether it lives."""

import os
import re
import signal

# Which DDS vendor a mapped library belongs to (matched against the file name).
DDS_LIBRARY_PATTERNS = {
    "fastdds": re.compile(r"^libfastrtps\.so"),
    "cyclonedds": re.compile(r"^libddsc\.so"),
}


def read_maps(pid):
    """The lines of /proc/PID/maps, or [] when the process is gone or unreadable."""
    try:
        with open(f"/proc/{pid}/maps", encoding="utf-8", errors="replace") as handle:
            return handle.readlines()
    except OSError:
        return []


def mapped_paths(map_lines):
    """The distinct file paths in /proc/PID/maps lines (the sixth field), in order."""
    paths = []
    for line in map_lines:
        fields = line.split(None, 5)
        if len(fields) == 6 and fields[5].startswith("/"):
            path = fields[5].rstrip("\n")
            if path.endswith(" (deleted)"):
                path = path[: -len(" (deleted)")]
            if path not in paths:
                paths.append(path)
    return paths


def match_libraries(paths, patterns):
    """{label: [paths whose file name matches patterns[label]]} for the labels that match."""
    found = {}
    for path in paths:
        name = os.path.basename(path)
        for label, pattern in patterns.items():
            if pattern.search(name):
                found.setdefault(label, []).append(path)
    return found


def mapped_libraries(pid, patterns=None):
    """match_libraries() on the live maps of pid; the DDS vendors by default."""
    return match_libraries(mapped_paths(read_maps(pid)), patterns or DDS_LIBRARY_PATTERNS)


def _stat_fields(pid):
    """/proc/PID/stat fields from field 3 (state) on, or None when the process is gone."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8", errors="replace") as handle:
            stat = handle.read()
    except OSError:
        return None
    # The command name (field 2) may contain spaces and ')', so split after its last ')'.
    return stat[stat.rfind(")") + 2:].split()


def start_ticks(pid):
    """The process start time in clock ticks since boot (/proc/PID/stat field 22), or None.

    Together with the pid it identifies a process even after the pid is reused."""
    fields = _stat_fields(pid)
    return int(fields[19]) if fields and len(fields) > 19 else None


def is_alive(pid, ticks=None):
    """Whether pid runs (not a zombie) and, if ticks is given, is the same process as then."""
    fields = _stat_fields(pid)
    if not fields or fields[0] in ("Z", "X"):
        return False
    return ticks is None or (len(fields) > 19 and int(fields[19]) == ticks)


def live_process_groups():
    """The ids of the process groups that have a live (non-zombie) member, from /proc.

    Zombies are left out: an orphaned zombie is not ours to reap and holds no resources."""
    groups = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            fields = _stat_fields(entry)
            if fields and len(fields) > 2 and fields[0] not in ("Z", "X"):
                groups.add(int(fields[2]))
    return groups


def signal_name(number):
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"
