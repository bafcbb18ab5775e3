"""tandem run: start the system, wait for the plant to finish the scenario, stop everything."""

import os
import sys
import time

from . import options, report
from .command import Subcommand
from .errors import RunFailure
from .plan import build_plan, prepare_out_dir
from .signals import StopSignals
from .supervisor import POLL_S, Supervisor

DEFAULT_TIMEOUT_S = 600.0
# Another service may finish cleanly a moment before the plant does (at the end of the
# scenario); only if the plant has not finished within this grace is it a failure.
CLEAN_EXIT_GRACE_S = 2.0

DESCRIPTION = """\
Run a scenario to completion. The services of the compose file start in depends_on order;
the run succeeds when the plant exits with code 0. Any other service exiting (or the plant
failing) that its restart policy does not restart fails the run: everything is stopped and
the exit code is 1. Logs go to DIR/logs/<service>.log, the process table to
DIR/processes.json. Exit codes: 0 success, 1 failure or timeout, 2 usage or configuration
error, 128+N interrupted by signal N."""


def configure(parser):
    options.add_system_options(parser, out_required=True)
    parser.add_argument("--timeout-s", metavar="S", type=options.positive_seconds,
                        default=DEFAULT_TIMEOUT_S,
                        help=f"stop and fail after S seconds (default {DEFAULT_TIMEOUT_S:g})")
    parser.add_argument("--quiet", action="store_true", help="no end summary")


def run(args):
    out_dir = os.path.abspath(args.out)
    plan = build_plan(args, out_dir)
    prepare_out_dir(out_dir)
    supervisor = Supervisor(plan.services, final_on_success={plan.plant})
    with StopSignals() as signals:
        started = time.monotonic()
        try:
            supervisor.start_all(should_abort=lambda: signals.received is not None)
            failure = _watch(supervisor, plan, args, signals, started)
        except RunFailure as error:
            failure = str(error)
        finally:
            killed = supervisor.stop_all()
            report.write_processes(out_dir, supervisor.records())
    _report_sigkills(killed)
    if not args.quiet:
        status = "failed" if failure or signals.received else "finished"
        print(f"tandem run: {status} after {time.monotonic() - started:.1f} s; "
              f"output in {out_dir}")
        print(report.summary_table(supervisor.records()))
    if signals.received:
        print(f"tandem run: interrupted by {signals.name}; all services stopped", file=sys.stderr)
        return signals.exit_code
    if failure:
        print(f"tandem run: {failure}", file=sys.stderr)
        return 1
    return 0


def _watch(supervisor, plan, args, signals, started):
    """Poll until the plant finishes (None), or a failure (its message), or a signal."""
    deadline = started + args.timeout_s
    clean_exit = None  # (Exit, when) of a non-plant service that exited with code 0
    sampled = False
    while signals.received is None:
        now = time.monotonic()
        exits = supervisor.check(now)
        if any(e.name == plan.plant and e.clean for e in exits):
            return None
        for event in exits:
            if event.restarting:
                _note(args, f"service '{event.name}' {event.service.describe_exit()}; "
                            f"restarting ({event.service.spec.restart.describe()})")
            elif not event.clean or event.name == plan.plant:
                return _failure_message(event.service)
            elif clean_exit is None:
                clean_exit = (event, now)
        if clean_exit and now - clean_exit[1] > CLEAN_EXIT_GRACE_S:
            return _failure_message(clean_exit[0].service) + " (before the plant finished)"
        if not sampled and supervisor.sample_dds(now):
            report.write_processes(plan.out_dir, supervisor.records())
            sampled = True
        if now >= deadline:
            running = ", ".join(supervisor.running()) or "nothing"
            return f"timed out after {args.timeout_s:g} s; still running: {running}"
        time.sleep(POLL_S)
    return None


def _failure_message(service):
    line = report.last_line(service.spec.log_path) or "(no output)"
    return f"service '{service.spec.name}' failed ({service.describe_exit()}): {line}"


def _report_sigkills(killed):
    if killed:
        names = ", ".join(f"{s.spec.name} (pid {s.pid})" for s in killed)
        print(f"tandem run: had to kill with SIGKILL: {names}", file=sys.stderr)


def _note(args, message):
    if not args.quiet:
        print(f"tandem run: {message}", file=sys.stderr)


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
