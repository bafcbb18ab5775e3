"""`recovered_s`: how long after a fault the chain flew the vehicle well again, from the plant's
trajectory.csv (100 Hz rows).

A row is *disturbed* when an agent's failsafe flew that step (`control_mode` != 0) or the
position error |p - p_ref| is at least 5 cm. Recovery is the first moment after the fault's
first disturbed row from which the rows stay undisturbed for `HOLD_S`; the recovery time is
that moment minus the fault's time. A fault that disturbed nothing recovered at once (0.0); one
after which the chain never flew well again (e.g. a controller killed for good: the agents
land on their own) has None."""

import csv
import math
import os

ERROR_LIMIT_M = 0.05
HOLD_S = 0.5
TRAJECTORY_FILE = "trajectory.csv"


def read_rows(out_dir):
    """(t_s, position error m, control_mode) per row, or None without a usable trajectory."""
    path = os.path.join(out_dir, TRAJECTORY_FILE)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            rows = []
            for row in reader:
                error = math.dist([float(row[c]) for c in ("x_m", "y_m", "z_m")],
                                  [float(row[c]) for c in ("x_ref_m", "y_ref_m", "z_ref_m")])
                rows.append((float(row["t_s"]), error, float(row.get("control_mode", 0.0))))
            return rows
    except (OSError, KeyError, ValueError):
        return None


def recovered_after(rows, fault_t_s):
    """Seconds from fault_t_s to recovery (see the module text), or None."""
    if rows is None or fault_t_s is None:
        return None
    after = [r for r in rows if r[0] >= fault_t_s]
    disturbed = [i for i, r in enumerate(after) if r[2] != 0 or not r[1] < ERROR_LIMIT_M]
    if not disturbed:
        return 0.0 if after else None
    start = None
    for t_s, error, mode in after[disturbed[0]:]:
        if mode == 0 and error < ERROR_LIMIT_M:
            if start is None:
                start = t_s
            if t_s - start >= HOLD_S:
                return start - fault_t_s
        else:
            start = None
    return None
