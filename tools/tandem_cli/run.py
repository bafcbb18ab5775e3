"""tandem run: start the system, wait for the plant to finish the scenario, stop everything."""

import os
import sys
import time

from . import fault, fault_table, hosts, netns, options, paths, progress, report, run_end
from .command import Subcommand
from .errors import RunFailure
from .plan import build_plan, check_services, prepare_out_dir
from .signals import StopSignals
from .supervisor import POLL_S, Supervisor, outrank_the_chain

DEFAULT_TIMEOUT_S = 600.0
# Another service may finish cleanly a moment before the plant does (at the end of the
# scenario); only if the plant has not finished within this grace is it a failure.
CLEAN_EXIT_GRACE_S = 2.0

DESCRIPTION = """\
Run a scenario to completion. The services of the compose file start in depends_on order;
the run succeeds when the plant exits with code 0. Any other service exiting (or the plant
failing) that its restart policy does not restart fails the run: everything is stopped and
the exit code is 1. Logs go to DIR/logs/<service>.log, the process table to
DIR/processes.json. --fault SPEC injects a fault (see docs/runner.md, "Fault injection"):
kill:SERVICE@T, stop:SERVICE@T+D, restart:SERVICE@T at sim time T (D in wall seconds), and
delay:TOPIC@T=MS, drop:TOPIC@T+D=P, corrupt:TOPIC@T+D passed to the services in
TANDEM_FAULTS. An injected fault never fails the run by itself.

--hosts FILE places the services on hosts (deploy/hosts.yaml is the default layout): each
host is a network namespace with its own address, joined by a bridge namespace, and the
services use the lan network profile on it; the namespaces are removed at the end, also
when interrupted. Link faults between hosts: netem:HOST@T=MS[,jitter=MS][,loss=PCT] (tc netem
on the host's link from sim time T on) and partition:HOST@T+D (the link down for D s of
wall time). See docs/deployment.md.

Exit codes: 0 success, 1 failure or timeout, 2 usage or configuration error, 128+N
interrupted by signal N."""


def configure(parser):
    options.add_system_options(parser, out_required=True)
    parser.add_argument("--timeout-s", metavar="S", type=options.positive_seconds,
                        default=DEFAULT_TIMEOUT_S,
                        help=f"stop and fail after S seconds (default {DEFAULT_TIMEOUT_S:g})")
    parser.add_argument("--quiet", action="store_true", help="no end summary")
    parser.add_argument("--hosts", metavar="FILE",
                        help="place the services on hosts, each a network namespace "
                             "(e.g. deploy/hosts.yaml; needs root)")
    options.add_fault_option(parser)


def run(args):
    out_dir = os.path.abspath(args.out)
    plan = build_plan(args, out_dir)
    names = [spec.name for spec in plan.services]
    layout = hosts.load(args.hosts, names) if args.hosts else None
    faults = fault.parse_all(args.faults, names, hosts=layout.names() if layout else None)
    check_services(plan)
    if layout:
        netns.check_available()
    prepare_out_dir(out_dir)
    fault.prepare(plan, os.path.join(out_dir, fault.CLOCK_FILE_NAME), faults)
    network = (_place_on_hosts(plan, layout, out_dir, paths.bin_dir(args.invoked_as))
               if layout else None)
    supervisor = Supervisor(plan.services, final_on_success={plan.plant})
    outrank_the_chain(paths.scheduling_plan())
    injector = fault.Injector(supervisor, fault.clock_path_of(plan), faults,
                              log=lambda message: _note(args, message), network=network)
    injector.log_dir = os.path.join(out_dir, "logs")
    total_s, rate_hz = _sim_extent(plan, args)
    # On a terminal: sim time of total and steps/s on one line; silent otherwise.
    args.progress = progress.Progress(total=total_s, unit="s", label="tandem run: sim",
                                      rate_scale=rate_hz or 1.0,
                                      rate_unit="steps/s" if rate_hz else "sim s/s",
                                      enabled=False if args.quiet else None)
    with StopSignals() as signals:
        started = time.monotonic()
        try:
            if network:
                stale = netns.remove_stale()
                if stale:
                    _note(args, f"removed namespaces left by an earlier run: {', '.join(stale)}")
                network.create()
            supervisor.start_all(should_abort=lambda: signals.received is not None)
            failure = _watch(supervisor, plan, args, signals, started, injector)
        except RunFailure as error:
            failure = run_end.Failure("start-failed", str(error))
        finally:
            args.progress.close()
            injector.release()
            killed = supervisor.stop_all()
            if network:
                network.remove()
            report.write_processes(out_dir, supervisor.records())
    _report_sigkills(killed)
    exit_code = signals.exit_code if signals.received else 1 if failure else 0
    _record_end(out_dir, failure, signals, exit_code, report.scheduling_by_service(supervisor.records()))
    summary = _save_faults(out_dir, injector, plan) if faults else None
    if not args.quiet:
        status = "failed" if failure or signals.received else "finished"
        print(f"tandem run: {status} after {time.monotonic() - started:.1f} s; "
              f"output in {out_dir}")
        print(report.summary_table(supervisor.records()))
        if faults:
            print()
            print(fault_table.table((summary or {}).get("faults") or injector.records(), summary))
    _report_unfired(injector)
    if signals.received:
        print(f"tandem run: interrupted by {signals.name}; all services stopped", file=sys.stderr)
        return signals.exit_code
    if failure:
        print(f"tandem run: {failure}", file=sys.stderr)
    return exit_code


def _record_end(out_dir, failure, signals, exit_code, scheduling=None):
    """summary.json `end`: how and why the run ended (run_end)."""
    if signals.received:
        reason, detail, service = "signal", f"interrupted by {signals.name}", None
        if failure:
            detail += f" (after: {failure})"
    elif failure:
        reason, detail, service = failure.reason, failure.detail, failure.service
    else:
        reason, detail, service = "completed", "the plant finished the scenario", None
    path, _ = run_end.record(out_dir, reason, detail, exit_code, service, scheduling)
    if os.path.basename(path) != fault_table.SUMMARY_FILE:
        print(f"tandem run: {os.path.join(out_dir, fault_table.SUMMARY_FILE)} is not a JSON "
              f"object; how the run ended is in {path}", file=sys.stderr)


def _place_on_hosts(plan, layout, out_dir, bin_dir):
    """Each service runs inside its host's namespace on the lan profile, with that host's
    network file (written to DIR/hosts/<host>.yaml: its address, and in peers mode every
    host's address as unicast peers)."""
    network = netns.Network(layout, bin_dir=bin_dir)
    directory = os.path.join(out_dir, "hosts")
    os.makedirs(directory, exist_ok=True)
    files = {}
    for host in layout.hosts:
        path = os.path.join(directory, f"{host.name}.yaml")
        peers = layout.peers() if layout.discovery == "peers" else []
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(f"# host {host.name} of {layout.path}, namespace "
                         f"{network.namespace(host.name)}\n"
                         f"interface: {host.address}\npeers: [{', '.join(peers)}]\n")
        files[host.name] = path
    for spec in plan.services:
        host = layout.host_of(spec.name)
        spec.host = host.name
        spec.argv = [*network.exec_prefix(host.name), *spec.argv,
                     "--network-profile", "lan", "--lan-config", files[host.name]]
        # The options decide; lan settings of the runner's own environment must not mix in.
        spec.env.update(TANDEM_NETWORK_PROFILE="lan", TANDEM_LAN_CONFIG="",
                        TANDEM_LAN_INTERFACE="", TANDEM_LAN_PEERS="")
    return network


def _watch(supervisor, plan, args, signals, started, injector):
    """Poll until the plant finishes (None), or a failure (run_end.Failure), or a signal."""
    deadline = started + args.timeout_s
    clean_exit = None  # (Exit, when) of a non-plant service that exited with code 0
    sampled = False
    clock_path = fault.clock_path_of(plan)
    while signals.received is None:
        now = time.monotonic()
        args.progress.update(fault.read_clock(clock_path))
        exits = supervisor.check(now)
        if any(e.name == plan.plant and e.clean and not e.restarting for e in exits):
            return None
        for event in exits:
            if event.restarting:
                why = ("the restart fault" if event.injected == "restart"
                       else event.service.spec.restart.describe())
                cause = " by an injected fault" if event.injected == "kill" else ""
                _note(args, f"service '{event.name}' {event.description}{cause}; "
                            f"restarting ({why})")
            elif event.injected and event.name != plan.plant:
                # The system is expected to survive the loss (failsafe); only the plant's
                # outcome decides the run.
                _note(args, f"service '{event.name}' {event.description} by an "
                            f"injected fault; not restarted (policy "
                            f"{event.service.spec.restart.describe()})")
            elif not event.clean or event.name == plan.plant:
                injected = " (after an injected fault)" if event.injected else ""
                peer_timeout = (event.name == plan.plant and
                                event.service.exit_code == run_end.PLANT_PEER_TIMEOUT_EXIT)
                return run_end.Failure("peer-timeout" if peer_timeout else "service-failed",
                                       _failure_message(event.service) + injected, event.service)
            elif clean_exit is None:
                clean_exit = (event, now)
        if clean_exit and now - clean_exit[1] > CLEAN_EXIT_GRACE_S:
            return run_end.Failure("service-failed", _failure_message(clean_exit[0].service)
                                   + " (before the plant finished)", clean_exit[0].service)
        if not sampled and supervisor.sample_dds(now):
            report.write_processes(plan.out_dir, supervisor.records())
            sampled = True
        if now >= deadline:
            running = ", ".join(supervisor.running()) or "nothing"
            return run_end.Failure("timeout", f"timed out after {args.timeout_s:g} s; "
                                              f"still running: {running}")
        injector.wait(POLL_S)
    return None


def _failure_message(service):
    line = report.last_line(service.spec.log_path) or "(no output)"
    return f"service '{service.spec.name}' failed ({service.describe_exit()}): {line}"


def _report_sigkills(killed):
    if killed:
        names = ", ".join(f"{s.spec.name} (pid {s.pid})" for s in killed)
        print(f"tandem run: had to kill with SIGKILL: {names}", file=sys.stderr)


def _save_faults(out_dir, injector, plan):
    """summary.json gains `faults`; returns the plant's summary (for the end table)."""
    path, summary = fault_table.merge_summary(out_dir, injector.records(), plan)
    if os.path.basename(path) != fault_table.SUMMARY_FILE:
        print(f"tandem run: {os.path.join(out_dir, fault_table.SUMMARY_FILE)} is not a JSON "
              f"object; the faults are in {path}", file=sys.stderr)
    return summary


def _report_unfired(injector):
    for entry in injector.entries:
        if entry.status == "not fired":
            print(f"tandem run: fault {entry.fault.spec} {entry.detail}", file=sys.stderr)


def _sim_extent(plan, args):
    """(scenario duration in s, control rate in Hz) for the progress line; None if unknown."""
    env = plan.services[0].env if plan.services else {}
    try:
        import yaml  # python3-yaml; the progress line does without it

        with open(env["TANDEM_SCENARIO"], encoding="utf-8") as handle:
            total = float(yaml.safe_load(handle)["duration_s"])
        with open(env["TANDEM_PARAMS"], encoding="utf-8") as handle:
            rate = float(yaml.safe_load(handle)["control"]["rate_hz"])
        for pair in args.overrides:
            key, _, value = pair.partition("=")
            if key.strip() == "control.rate_hz":
                rate = float(value)
        return total, rate
    except (ImportError, OSError, KeyError, TypeError, ValueError, AttributeError):
        return None, None
    except Exception:  # noqa: BLE001  (a YAML error: the services will report it properly)
        return None, None


def _note(args, message):
    if getattr(args, "progress", None):
        args.progress.close()
    if not args.quiet:
        print(f"tandem run: {message}", file=sys.stderr)


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
