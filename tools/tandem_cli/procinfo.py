"""What /proc says about a process: its mapped files, its start time, whether it lives, how it
is scheduled."""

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


# /proc/PID/stat `policy` (field 41) values, as the kernel's constants name them.
POLICY_NAMES = {0: "SCHED_OTHER", 1: "SCHED_FIFO", 2: "SCHED_RR", 3: "SCHED_BATCH", 5: "SCHED_IDLE",
                6: "SCHED_DEADLINE"}


def _status_value(pid, key):
    """A line's value from /proc/PID/status ('VmLck', 'Cpus_allowed_list'), or None."""
    try:
        with open(f"/proc/{pid}/status", encoding="utf-8", errors="replace") as handle:
            for line in handle:
                name, _, value = line.partition(":")
                if name == key:
                    return value.strip()
    except OSError:
        pass
    return None


def _thread_scheduling(pid, tid):
    """(policy name, rt priority) of one thread from /proc/PID/task/TID/stat, or None."""
    fields = _stat_fields(f"{pid}/task/{tid}")
    if not fields or len(fields) <= 38:
        return None
    policy = int(fields[38])
    return POLICY_NAMES.get(policy, f"policy {policy}"), int(fields[37])


def scheduling(pid):
    """How the kernel schedules pid, read back: the main thread's policy and priority, how
    many threads run with each policy and priority, the locked memory and the CPUs it may
    use. None when the process is gone."""
    main = _thread_scheduling(pid, pid)
    if main is None:
        return None
    threads = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        tids = []
    for tid in tids:
        entry = _thread_scheduling(pid, tid)
        if entry:
            key = f"{entry[0]} {entry[1]}"
            threads[key] = threads.get(key, 0) + 1
    locked = _status_value(pid, "VmLck")
    return {"policy": main[0], "priority": main[1],
            "threads": dict(sorted(threads.items())),
            "memory_locked_kib": int(locked.split()[0]) if locked else None,
            "cpus": _status_value(pid, "Cpus_allowed_list")}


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
