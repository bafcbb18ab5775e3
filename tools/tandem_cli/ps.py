"""tandem ps: the services of a system started with `tandem up`."""

import json
import sys
import time

from . import options, procinfo, report, state
from .command import Subcommand
from .errors import RunFailure

DESCRIPTION = """\
List the services of the system started with 'tandem up' (same --compose and --domain):
SERVICE, PID, STATUS (running, restarting, exited (CODE), stopped, gone), VENDOR, RESTARTS,
UPTIME. Exit code 1 when nothing is up."""


def configure(parser):
    options.add_compose_options(parser)
    parser.add_argument("--json", action="store_true", help="print the state as JSON")


def run(args):
    state_dir = state.locate(args)
    current = state.read(state_dir)
    if current is None:
        raise RunFailure(f"nothing is up (no state in {state_dir})")
    if not state.supervisor_alive(current):
        print(f"tandem ps: warning: the supervisor (pid {current['supervisor_pid']}) is not "
              f"running; this state is stale: run 'tandem down'", file=sys.stderr)
    services = [{**record, "status": status_of(record)} for record in current["services"]]
    if args.json:
        print(json.dumps({**current, "services": services}, indent=2))
        return 0
    now = time.time()
    rows = [(r["name"], r["pid"] or "-", r["status"], r["vendor"], r["restarts"],
             uptime(r, now)) for r in services]
    print(report.format_table(("SERVICE", "PID", "STATUS", "VENDOR", "RESTARTS", "UPTIME"),
                              rows))
    return 0


def status_of(record):
    """The recorded status, checked against /proc: a 'running' pid that is gone is 'gone'."""
    status = record["status"]
    if status in ("running", "stopping") and not procinfo.is_alive(record["pid"],
                                                                    record.get("pid_ticks")):
        return "gone"
    if status == "exited":
        return f"exited ({report.exit_text(record)})"
    return status


def uptime(record, now):
    if record["status"] != "running" or not record.get("started_at"):
        return "-"
    return format_duration(now - record["started_at"])


def format_duration(seconds):
    seconds = int(max(0, seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, seconds = divmod(rest, 60)
    if hours:
        return f"{hours}h{minutes:02d}m"
    if minutes:
        return f"{minutes}m{seconds:02d}s"
    return f"{seconds}s"


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
