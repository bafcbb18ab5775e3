"""How a run ended, in summary.json `end` (docs/runner.md, "How a run ends").

The plant writes its flight record (trajectory.csv, summary.json) however its flight ends and
says in `end` why it ended from where it stands. The runner knows more (which service failed,
an interrupt, its own timeout): it sets `end` to its own account and keeps the plant's under
`end.plant`. `steps_flown` is the plant's count of the steps it flew (null when the plant wrote
no `end`); `trajectory_rows` the complete rows trajectory.csv holds (the plant streams it,
so a plant killed mid-flight leaves every row it had logged; one row every
`end.plant.log_every_steps` steps)."""

import os

from . import fault_table, recovery
from .report import write_json

END_FILE = "end.json"  # only when summary.json is not a JSON object (not ours to overwrite)

# Reasons: completed, peer-timeout (the plant gave up on its peers, exit code 3),
# service-failed (a service exited or was killed and not restarted), timeout (the runner's
# --timeout-s), signal (the runner was interrupted), start-failed (a service did not start).
PLANT_PEER_TIMEOUT_EXIT = 3


class Failure:
    """Why `tandem run` failed: reason (see above), detail (the message printed) and the
    service concerned, if any."""

    def __init__(self, reason, detail, service=None):
        self.reason, self.detail, self.service = reason, detail, service

    def __str__(self):
        return self.detail


def trajectory_rows(out_dir):
    """Complete data rows of trajectory.csv (ended by a newline; the header excluded); None
    without the file."""
    path = os.path.join(out_dir, recovery.TRAJECTORY_FILE)
    try:
        with open(path, "rb") as handle:
            lines = handle.read().count(b"\n")
    except OSError:
        return None
    return max(0, lines - 1)


def service_entry(service):
    """The failed service as it ended: name, exit code or signal, restarts."""
    if service is None:
        return None
    return {"name": service.spec.name, "exit_code": service.exit_code,
            "signal": service.exit_signal, "restarts": service.restarts}


def record(out_dir, reason, detail, exit_code, service=None, scheduling=None):
    """Set summary.json `end` (creating summary.json if the plant wrote none: its flight record
    is then missing, which `end.detail` says); `scheduling` (report.scheduling_by_service), if
    given, goes in beside it. Returns (the path written, the end object)."""
    summary = fault_table.read_summary(out_dir)
    rows = trajectory_rows(out_dir)
    end = {"reason": reason, "detail": detail, "exit_code": exit_code, "steps_flown": None,
           "trajectory_rows": rows}
    if service is not None:
        end["service"] = service_entry(service)
    if summary is None:
        path = os.path.join(out_dir, END_FILE)
        write_json(path, {"end": end, **({"scheduling": scheduling} if scheduling is not None else {})})
        return path, end
    plant_end = summary.get("end")
    if isinstance(plant_end, dict):
        end["plant"] = plant_end
        end["steps_flown"] = plant_end.get("steps_flown")
    else:
        missing = [name for name, present in ((recovery.TRAJECTORY_FILE, rows is not None),
                                              (fault_table.SUMMARY_FILE, bool(summary)))
                   if not present]
        end["detail"] = (f"{detail}; the plant wrote no flight record"
                         + (f" ({', '.join(missing)} missing)" if missing else ""))
    path = os.path.join(out_dir, fault_table.SUMMARY_FILE)
    extra = {"scheduling": scheduling} if scheduling is not None else {}
    write_json(path, {**summary, "end": end, **extra})
    return path, end


def merge_scheduling(out_dir, scheduling):
    """summary.json gains `scheduling` (report.scheduling_by_service) when the plant wrote a
    summary that is a JSON object (`tandem up`, whose end is the supervisor's stop)."""
    summary = fault_table.read_summary(out_dir)
    if summary:
        write_json(os.path.join(out_dir, fault_table.SUMMARY_FILE), {**summary, "scheduling": scheduling})
