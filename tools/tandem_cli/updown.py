"""tandem up / down / _supervise: a long-running system in the background, compose style.

`up` validates everything, writes the plan into the state directory and starts a detached
supervisor (`tandem _supervise`, in its own session) which starts the services, restarts them
by their policies and records their state. `down` sends the supervisor SIGTERM, waits until
every process is gone and removes the state directory."""

import os
import signal
import subprocess
import sys
import time

from . import chaos, fault, fault_table, options, paths, procinfo, report, run_end, state
from .command import Subcommand
from .compose import project_name
from .errors import RunFailure, UsageError
from .plan import Plan, build_plan, check_services, compose_path, prepare_out_dir
from .signals import StopSignals
from .supervisor import POLL_S, Supervisor, outrank_the_chain, stop_process_groups

UP_READY_TIMEOUT_S = 15.0
DOWN_TIMEOUT_S = 15.0  # the supervisor's stop sequence takes at most about 7 s

UP_DESCRIPTION = """\
Start the system in the background and return. A detached supervisor keeps the services
running, restarting them by their restart policies; a service that exits and is not
restarted stays exited (see 'tandem ps'). When the plant finishes its scenario (exit 0)
the other services keep running until 'tandem down'. One system per compose project
and domain: its state lives in $TANDEM_STATE_DIR or /tmp/tandem-$UID/<project>-<domain>.
The services get TANDEM_SIM_CLOCK_FILE=<state dir>/.sim_clock, the sim time that
'tandem chaos' faults wait for."""

DOWN_DESCRIPTION = """\
Stop the system started with 'tandem up' (same --compose and --domain): the supervisor
stops every service (SIGINT, then SIGTERM, then SIGKILL), then the state is removed. Also
cleans up after a supervisor that died, stopping the services it left behind."""


def configure_up(parser):
    options.add_system_options(parser, out_required=False)


def run_up(args):
    project = project_name(compose_path(args), dict(os.environ))
    domain = options.domain_id(args.domain)
    out_dir = os.path.abspath(args.out or _default_out_dir(project, domain))
    plan = build_plan(args, out_dir)
    check_services(plan)
    state_dir = paths.state_dir(plan.project, plan.domain)
    _claim(state_dir)
    supervisor = None
    try:
        prepare_out_dir(out_dir)
        fault.prepare(plan, os.path.join(state_dir, fault.CLOCK_FILE_NAME))
        state.write(state_dir, plan.to_dict(), state.PLAN_FILE)
        supervisor = _spawn_supervisor(state_dir)
        current = _wait_until_started(state_dir, supervisor)
    except BaseException:
        _abandon(state_dir, supervisor)
        raise
    print(f"tandem up: {len(current['services'])} services running (project {plan.project}, "
          f"domain {plan.domain}); logs in {out_dir}/logs; state in {state_dir}")
    return 0


def _abandon(state_dir, supervisor):
    """A failed or interrupted `up` leaves nothing behind: stop the supervisor, drop the state."""
    if supervisor is not None and supervisor.poll() is None:
        supervisor.send_signal(signal.SIGTERM)
        try:
            supervisor.wait(DOWN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            supervisor.kill()
            supervisor.wait()
    leftovers = state.live_service_groups(state.read(state_dir))
    if leftovers:
        stop_process_groups(leftovers)
    state.remove(state_dir)


def _default_out_dir(project, domain):
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return os.path.join(paths.state_root(), "runs", f"{project}-{domain}-{stamp}")


def _claim(state_dir):
    """Create the state directory, or fail clearly if a system is already up there."""
    os.makedirs(os.path.dirname(state_dir), exist_ok=True)
    try:
        os.mkdir(state_dir)
        return
    except FileExistsError:
        pass
    current = state.read(state_dir)
    if state.supervisor_alive(current):
        raise RunFailure(f"already up (supervisor pid {current['supervisor_pid']}, state in "
                         f"{state_dir}); run 'tandem down' first")
    starting = current is None and time.time() - os.path.getmtime(state_dir) < UP_READY_TIMEOUT_S
    if starting:
        raise RunFailure(f"another 'tandem up' is starting (state in {state_dir})")
    if state.live_service_groups(current):
        raise RunFailure(f"a previous supervisor died and left services running (state in "
                         f"{state_dir}); run 'tandem down' first")
    state.remove(state_dir)  # stale: nothing of it runs any more
    os.mkdir(state_dir)


def _spawn_supervisor(state_dir):
    env = dict(os.environ)
    try:
        # The supervisor checks the specs of `tandem chaos` with the parser found from here
        # (beside the invoked `tandem`); it runs from the source tree itself.
        env[fault.FAULTSPEC_ENV] = os.path.abspath(fault.parser_path())
    except UsageError:
        pass  # chaos will say so
    with open(os.path.join(state_dir, state.SUPERVISOR_LOG), "w", encoding="utf-8") as log:
        return subprocess.Popen([sys.executable, paths.ENTRY_SCRIPT, "_supervise", state_dir],
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, cwd="/", env=env)


def _wait_until_started(state_dir, supervisor):
    deadline = time.monotonic() + UP_READY_TIMEOUT_S
    while time.monotonic() < deadline:
        current = state.read(state_dir)
        if current and current.get("status") == "running":
            return current
        if supervisor.poll() is not None:
            reason = (current or {}).get("error") or report.last_line(
                os.path.join(state_dir, state.SUPERVISOR_LOG))
            raise RunFailure(f"the services could not be started: {reason}")
        time.sleep(POLL_S)
    raise RunFailure(f"the services did not start within {UP_READY_TIMEOUT_S:g} s "
                     f"(see {os.path.join(state_dir, state.SUPERVISOR_LOG)})")


def configure_supervise(parser):
    parser.add_argument("state_dir", help="state directory written by 'tandem up'")


def run_supervise(args):
    plan_data = state.read(args.state_dir, state.PLAN_FILE)
    if plan_data is None:
        raise UsageError(f"{args.state_dir}: no readable {state.PLAN_FILE}")
    plan = Plan.from_dict(plan_data)
    supervisor = Supervisor(plan.services)
    outrank_the_chain(paths.scheduling_plan())
    injector = fault.Injector(supervisor, fault.clock_path_of(plan), log=_log)
    rejected = {}  # chaos request -> why the supervisor could not take it
    header = {"project": plan.project, "domain": plan.domain, "out_dir": plan.out_dir,
              "compose": plan.compose_path, "supervisor_pid": os.getpid(),
              "supervisor_ticks": procinfo.start_ticks(os.getpid()), "started_at": time.time()}

    def publish(status):
        state.write(args.state_dir, {**header, "status": status,
                                     "services": supervisor.records(),
                                     "faults": injector.state_records(),
                                     "chaos_rejected": rejected})

    with StopSignals() as signals:
        publish("starting")
        try:
            supervisor.start_all(should_abort=lambda: signals.received is not None)
            _keep_running(supervisor, plan, signals, publish, injector, args.state_dir,
                          rejected)
        except RunFailure as error:
            header["error"] = str(error)
            _log(str(error))
        finally:
            injector.release()
            publish("stopping")
            killed = supervisor.stop_all()
            if injector.entries:
                fault_table.merge_summary(plan.out_dir, injector.records(), plan)
            if killed:
                _log("had to kill with SIGKILL: " + ", ".join(s.spec.name for s in killed))
            report.write_processes(plan.out_dir, supervisor.records())
            run_end.merge_scheduling(plan.out_dir, report.scheduling_by_service(supervisor.records()))
            publish("stopped")
    return 0


def _keep_running(supervisor, plan, signals, publish, injector, state_dir, rejected):
    publish("running")
    last, sampled = None, False
    services = [spec.name for spec in plan.services]
    while signals.received is None:
        for tag, specs in chaos.take_requests(state_dir):
            try:
                injector.add(fault.parse_all(specs, services, source="chaos", allow_now=True,
                                             process_only=True), tag)
                _log(f"chaos request {tag}: {'; '.join(specs)}")
            except UsageError as error:  # `tandem chaos` checked them: only a stray file
                rejected[tag] = str(error)
                _log(f"chaos request {tag} rejected: {error}")
        for event in supervisor.check():
            verb = "restarting" if event.restarting else "not restarted"
            cause = f" (injected {event.injected})" if event.injected else ""
            _log(f"service '{event.name}' {event.description}{cause}; {verb}")
        # Fire what is due before publishing: `tandem chaos` then never sees a due fault as
        # pending, in particular not after the plant's exit (its clock stands still, and a
        # fault still pending then will not fire).
        injector.poll()
        if not sampled and supervisor.sample_dds():
            report.write_processes(plan.out_dir, supervisor.records())
            sampled = True
        records = (supervisor.records(), injector.state_records(), dict(rejected))
        if records != last:
            publish("running")
            last = records
        injector.wait(POLL_S)
    _log(f"received {signals.name}; stopping")


def _log(message):
    print(f"{time.strftime('%H:%M:%S')} tandem supervisor: {message}", flush=True)


def configure_down(parser):
    options.add_compose_options(parser)


def run_down(args):
    state_dir = state.locate(args)
    if not os.path.isdir(state_dir):
        print(f"tandem down: nothing is up (no state in {state_dir})")
        return 0
    current = state.read(state_dir)
    if state.supervisor_alive(current):
        os.kill(current["supervisor_pid"], signal.SIGTERM)
        if not _wait_gone(current):
            print(f"tandem down: the supervisor (pid {current['supervisor_pid']}) did not stop "
                  f"within {DOWN_TIMEOUT_S:g} s; killing it", file=sys.stderr)
            os.kill(current["supervisor_pid"], signal.SIGKILL)
    final = state.read(state_dir) or current
    leftovers = state.live_service_groups(final)
    killed = stop_process_groups(leftovers) if leftovers else []
    _report_down(final, leftovers, killed)
    state.remove(state_dir)
    return 0


def _wait_gone(current):
    deadline = time.monotonic() + DOWN_TIMEOUT_S
    while time.monotonic() < deadline:
        if not state.supervisor_alive(current):
            return True
        time.sleep(POLL_S)
    return False


def _report_down(final, leftovers, killed):
    records = (final or {}).get("services", [])
    sigkilled = [r["name"] for r in records if r.get("stopped_with") == "SIGKILL"
                 or r.get("pid") in killed]
    if leftovers:
        print(f"tandem down: stopped {len(leftovers)} service(s) left by a dead supervisor",
              file=sys.stderr)
    if sigkilled:
        print(f"tandem down: had to kill with SIGKILL: {', '.join(sigkilled)}", file=sys.stderr)
    print(f"tandem down: stopped {len(records)} services")


UP = Subcommand(configure=configure_up, run=run_up, description=UP_DESCRIPTION)
DOWN = Subcommand(configure=configure_down, run=run_down, description=DOWN_DESCRIPTION)
SUPERVISE = Subcommand(configure=configure_supervise, run=run_supervise,
                       description="Internal: the detached supervisor started by 'tandem up'.")
