"""The state directory of a system started with `tandem up`.

Files: plan.json (what to start, written by `up`), state.json (the supervisor's view of the
services, rewritten atomically on every change), supervisor.log (its own messages)."""

import json
import os
import shutil

from . import options, paths, procinfo
from .compose import project_name
from .plan import compose_path
from .report import write_json

PLAN_FILE = "plan.json"
STATE_FILE = "state.json"
SUPERVISOR_LOG = "supervisor.log"


def locate(args):
    """The state directory selected by --compose (its project name) and --domain."""
    project = project_name(compose_path(args), dict(os.environ))
    return paths.state_dir(project, options.domain_id(args.domain))


def read(state_dir, name=STATE_FILE):
    """A JSON file of the state directory, or None when it is missing or half-written."""
    try:
        with open(os.path.join(state_dir, name), encoding="utf-8") as handle:
            return json.load(handle)
    except (OSError, ValueError):
        return None


def write(state_dir, data, name=STATE_FILE):
    write_json(os.path.join(state_dir, name), data)


def supervisor_alive(state):
    return bool(state) and procinfo.is_alive(state["supervisor_pid"], state.get("supervisor_ticks"))


def live_service_groups(state):
    """The process groups of the recorded services that still have live members.

    A pid is never reused while a process group of that id exists, so a live group with a
    recorded leader pid is that service's group."""
    groups = procinfo.live_process_groups()
    return [record["pid"] for record in (state or {}).get("services", [])
            if record.get("pid") and record["pid"] in groups]


def remove(state_dir):
    shutil.rmtree(state_dir, ignore_errors=True)
