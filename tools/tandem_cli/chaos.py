"""tandem chaos: inject process-level faults into a system started with `tandem up`.

The faults are applied by the `up` supervisor, not by this command: the supervisor is the
parent of the services, so only it can start a `restart:` target again with the same
command and environment, and it must know that an exit was injected (a kill then follows
the restart policy like any failure, and is recorded as injected). This command validates
the specs against plan.json, hands them over as a request file in <state dir>/chaos/ and
waits for the supervisor's state.json to show them fired."""

import os
import time

from . import fault, fault_table, options, state
from .command import Subcommand
from .errors import RunFailure
from .plan import Plan
from .report import write_json
from .supervisor import POLL_S

REQUEST_DIR = "chaos"
ACCEPT_TIMEOUT_S = 10.0  # the supervisor looks for requests every 50 ms
DEFAULT_TIMEOUT_S = 600.0

DESCRIPTION = """\
Inject faults into the system started with 'tandem up' (same --compose and --domain):
  kill:SERVICE[@T]      SIGKILL; the restart policy decides whether it comes back
  stop:SERVICE[@T]+D    SIGSTOP, then SIGCONT after D seconds of wall time
  restart:SERVICE[@T]   SIGTERM, wait for the exit, start it again (whatever the policy)
T is the sim time (seconds: 12, 12.5, 12s) that the plant writes to
<state dir>/.sim_clock; '@now' or no '@T' means immediately. The supervisor applies them;
this command waits until every fault has fired (unless --no-wait) and prints what happened.
Bus-level faults (delay, drop, corrupt) are read by the services when they start: give them
to 'tandem run --fault'. Exit codes: 0 fired (or handed over with --no-wait), 1 nothing up
or not fired within --timeout-s, 2 a bad spec."""


def configure(parser):
    options.add_compose_options(parser)
    parser.add_argument("specs", nargs="+", metavar="SPEC", help="a fault (see above)")
    parser.add_argument("--no-wait", action="store_true",
                        help="return once the supervisor has taken the faults")
    parser.add_argument("--timeout-s", metavar="S", type=options.positive_seconds,
                        default=DEFAULT_TIMEOUT_S,
                        help=f"give up waiting after S seconds (default {DEFAULT_TIMEOUT_S:g}); "
                             f"the supervisor keeps unfired faults pending")


def run(args):
    state_dir = state.locate(args)
    current = state.read(state_dir)
    if current is None:
        raise RunFailure(f"nothing is up (no state in {state_dir})")
    if not state.supervisor_alive(current):
        raise RunFailure(f"the supervisor (pid {current['supervisor_pid']}) is not running; "
                         f"the state in {state_dir} is stale: run 'tandem down'")
    plan_data = state.read(state_dir, state.PLAN_FILE)
    if plan_data is None:
        raise RunFailure(f"{state_dir}: no readable {state.PLAN_FILE}")
    plan = Plan.from_dict(plan_data)
    fault.parse_all(args.specs, [spec.name for spec in plan.services], source="chaos",
                    allow_now=True, process_only=True)
    tag = submit(state_dir, args.specs)
    deadline = time.monotonic() + args.timeout_s
    entries = _wait(state_dir, current, lambda s: _accepted(s, tag, len(args.specs)),
                    min(deadline, time.monotonic() + ACCEPT_TIMEOUT_S), "take the faults")
    if not args.no_wait:
        entries = _wait(state_dir, current, lambda s: _fired(s, tag, plan.plant), deadline,
                        None) or _mine(state.read(state_dir), tag)
    summary = fault_table.read_summary(plan.out_dir) or {}
    print(fault_table.table(entries, summary))
    pending = [entry["spec"] for entry in entries if entry["status"] == "pending"]
    if pending and not args.no_wait:
        clock = fault.read_clock(fault.clock_path_of(plan))
        now = "the sim clock has not appeared" if clock is None else f"sim time is {clock:.3f} s"
        final = state.read(state_dir) or current
        plant = next((r for r in final["services"] if r["name"] == plan.plant), {})
        why = (f"the plant has exited ({now})" if plant.get("status") in ("exited", "stopped")
               else f"not within {args.timeout_s:g} s ({now})")
        raise RunFailure(f"not fired: {', '.join(pending)}: {why}; the supervisor keeps them "
                         f"pending until 'tandem down'")
    return 0


def submit(state_dir, specs):
    """Write a request for the supervisor; returns its tag."""
    directory = os.path.join(state_dir, REQUEST_DIR)
    os.makedirs(directory, exist_ok=True)
    tag = f"{time.time_ns()}-{os.getpid()}"
    write_json(os.path.join(directory, f"{tag}.json"), {"tag": tag, "specs": list(specs)})
    return tag


def take_requests(state_dir):
    """[(tag, specs)] of the requests waiting in the state directory, oldest first; each
    is removed as it is taken, so it is applied once."""
    directory = os.path.join(state_dir, REQUEST_DIR)
    try:
        names = sorted(name for name in os.listdir(directory) if name.endswith(".json"))
    except FileNotFoundError:
        return []
    taken = []
    for name in names:
        path = os.path.join(directory, name)
        request = state.read(directory, name)
        try:
            os.unlink(path)
        except FileNotFoundError:
            continue
        specs = (request or {}).get("specs")
        if isinstance(specs, list) and all(isinstance(spec, str) for spec in specs):
            taken.append((str(request.get("tag", name[:-5])), specs))
    return taken


def _mine(current, tag):
    return [entry for entry in (current or {}).get("faults", []) if entry.get("request") == tag]


def _accepted(current, tag, count):
    rejected = (current or {}).get("chaos_rejected", {}).get(tag)
    if rejected:
        raise RunFailure(f"the supervisor rejected the faults: {rejected}")
    mine = _mine(current, tag)
    return mine if len(mine) == count else None


def _fired(current, tag, plant):
    """The request's faults once none is pending; also once the plant has ended, since its
    clock then stands still and a later time will not come."""
    mine = _mine(current, tag)
    if mine and all(entry["status"] != "pending" for entry in mine):
        return mine
    status = {record["name"]: record["status"] for record in current.get("services", [])}
    if mine and status.get(plant) in ("exited", "stopped"):
        return mine
    return None


def _wait(state_dir, first, done, deadline, what):
    """Poll state.json until done(state) returns entries; None at the deadline when what is
    None, else a RunFailure naming what the supervisor did not do."""
    while True:
        current = state.read(state_dir)
        result = done(current) if current else None
        if result is not None:
            return result
        if not state.supervisor_alive(current or first):
            raise RunFailure(f"the supervisor (pid {first['supervisor_pid']}) stopped")
        if time.monotonic() >= deadline:
            if what is None:
                return None
            raise RunFailure(f"the supervisor did not {what} within {ACCEPT_TIMEOUT_S:g} s "
                             f"(see {os.path.join(state_dir, state.SUPERVISOR_LOG)})")
        time.sleep(POLL_S)


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
