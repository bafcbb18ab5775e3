"""Start, watch, restart and stop the service processes of a plan.

Each service runs in its own session (so its own process group): a terminal's Ctrl-C reaches
only the runner, which then stops every group itself, and a service's children are stopped
with it. The supervisor is single-threaded: the caller polls it every POLL_S."""

import ctypes
import os
import resource
import signal
import subprocess
import time

from . import procinfo
from .errors import RunFailure

POLL_S = 0.05
# The stop sequence: signal, then how long to wait for the process group to be gone.
STOP_SEQUENCE = ((signal.SIGINT, 3.0), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0))
# After the groups are gone: how long to wait for each process's exit status (stop_all).
EXIT_STATUS_WAIT_S = 2.0
DDS_SAMPLE_TIMEOUT_S = 10.0
DDS_SETTLE_S = 0.5  # keep sampling a little after the vendor's library appears
BACKOFF_FIRST_S, BACKOFF_MAX_S, BACKOFF_RESET_AFTER_S = 0.1, 5.0, 10.0

_PR_SET_PDEATHSIG = 1
try:
    _LIBC = ctypes.CDLL(None, use_errno=True)
except OSError:
    _LIBC = None


def _raise_soft_limits():
    """Real-time scheduling and locked memory as far as the hard limits allow
    (config/scheduling.yaml): an unprivileged user whose administrator granted an rtprio or
    memlock limit gets it without `ulimit` in every shell."""
    for limit in (resource.RLIMIT_RTPRIO, resource.RLIMIT_MEMLOCK):
        try:
            soft, hard = resource.getrlimit(limit)
            if soft != hard:
                resource.setrlimit(limit, (hard, hard))
        except (OSError, ValueError):
            pass


def _terminate_with_parent(parent_pid):
    """In the child before exec: get SIGTERM if the runner dies without stopping us; the soft
    rtprio and memlock limits raised to the hard ones."""
    _raise_soft_limits()
    if _LIBC is not None:
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


class DdsProbe:
    """Which DDS vendor libraries a process maps, sampled from /proc/PID/maps while it runs."""

    def __init__(self, patterns=None):
        self.patterns = patterns or procinfo.DDS_LIBRARY_PATTERNS
        self.reset(time.monotonic())

    def reset(self, now):
        self.found = {}  # vendor -> [paths]
        self.deadline = now + DDS_SAMPLE_TIMEOUT_S
        self.settle_until = None
        self.done = False

    def sample(self, pid, vendor, now):
        if self.done:
            return
        for label, libraries in procinfo.mapped_libraries(pid, self.patterns).items():
            known = self.found.setdefault(label, [])
            known.extend(path for path in libraries if path not in known)
        if vendor in self.found and self.settle_until is None:
            self.settle_until = now + DDS_SETTLE_S
        if now >= self.deadline or (self.settle_until is not None and now >= self.settle_until):
            self.done = True

    def library(self, vendor):
        """The mapped library of vendor, else of any vendor (a mismatch shows), else None."""
        for label in [vendor, *self.found]:
            if self.found.get(label):
                return self.found[label][0]
        return None

    def all_libraries(self):
        return sorted({path for paths in self.found.values() for path in paths})


class ServiceProcess:
    """One service: its current process, its exits and its restarts."""

    def __init__(self, spec):
        self.spec = spec
        self.popen = None
        self.pid = None
        self.pid_ticks = None
        self.started_at = None  # wall clock, for uptime
        self.started_mono = None
        self.status = "created"
        self.exit_code = None
        self.exit_signal = None
        self.restarts = 0
        self.failures_in_a_row = 0
        self.restart_at = None
        self.stopped_with = None  # the strongest signal the stop sequence sent
        # Set by fault injection before it signals the process: its exit is then expected.
        self.injected = None  # "kill" or "restart"
        self.fault_restart = False  # the next restart is a `restart:` fault's
        self.fault_restarts = 0  # restarts done for faults; they use none of the policy's
        self.dds = DdsProbe()
        self.scheduling = None  # procinfo.scheduling(), read once its middleware is up

    def start(self):
        env = {**os.environ, **self.spec.env}
        if self.restarts:
            # A restarted service waits longer for its predecessor's state (runtime::read_last).
            env["TANDEM_RESTART_COUNT"] = str(self.restarts)
        mode = "a" if self.restarts else "w"  # a restart keeps the earlier output
        with open(self.spec.log_path, mode, encoding="utf-8") as log:
            if self.restarts:
                log.write(f"--- tandem: restart {self.restarts} ---\n")
                log.flush()
            self.popen = subprocess.Popen(
                self.spec.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=env, start_new_session=True,
                preexec_fn=lambda parent=os.getpid(): _terminate_with_parent(parent))
        self.pid = self.popen.pid
        self.pid_ticks = procinfo.start_ticks(self.pid)
        self.started_at, self.started_mono = time.time(), time.monotonic()
        self.status, self.exit_code, self.exit_signal, self.restart_at = "running", None, None, None
        self.dds.reset(self.started_mono)
        self.scheduling = None

    def reap(self):
        """The exit status if the process has just been found exited, else None."""
        if self.popen is None or self.status not in ("running", "stopping"):
            return None
        code = self.popen.poll()
        if code is None:
            return None
        if code < 0:
            self.exit_code, self.exit_signal = None, procinfo.signal_name(-code)
        else:
            self.exit_code, self.exit_signal = code, None
        self.status = "stopped" if self.status == "stopping" else "exited"
        return code

    def describe_exit(self):
        if self.exit_signal:
            return f"killed by signal {self.exit_signal}"
        return f"exit code {self.exit_code}"

    def record(self):
        """This service as a processes.json / state entry."""
        return {
            "name": self.spec.name, "host": self.spec.host, "pid": self.pid,
            "pid_ticks": self.pid_ticks,
            "status": self.status, "vendor": self.spec.vendor,
            "dds_library": self.dds.library(self.spec.vendor),
            "dds_libraries_mapped": self.dds.all_libraries(),
            "scheduling": self.scheduling,
            "command": self.spec.argv, "exit_code": self.exit_code, "signal": self.exit_signal,
            "restarts": self.restarts, "restart_policy": self.spec.restart.describe(),
            "started_at": self.started_at, "log": self.spec.log_path,
            "stopped_with": procinfo.signal_name(self.stopped_with) if self.stopped_with else None,
        }


class Exit:
    """A service process that ended, and whether the supervisor will restart it.

    injected: the fault kind ("kill", "restart") that ended it, or None for an exit of its
    own: an injected end is expected and never a failure by itself."""

    def __init__(self, service, restarting, injected=None):
        self.service = service
        self.name = service.spec.name
        self.clean = service.exit_code == 0
        self.restarting = restarting
        self.injected = injected
        # Taken now: a restart without delay starts the new process (which clears the exit
        # status) within the same check().
        self.description = service.describe_exit()


def outrank_the_chain(plan_path):
    """The supervisor itself SCHED_FIFO one above the highest priority of the scheduling plan
    (config/scheduling.yaml), where allowed: it fires the faults and stops the system, and a
    chain at full lockstep speed on every core would otherwise delay both (a kill fired at
    sim time t landed tens of steps later). SCHED_RESET_ON_FORK: the services start with
    the normal scheduler and apply their own plan. Returns the priority, or None where the
    system refuses (the services then run unprivileged too, and say so)."""
    try:
        import yaml  # python3-yaml

        with open(plan_path, encoding="utf-8") as handle:
            plan = yaml.safe_load(handle)
        policy = plan.get("policy")
        priorities = {kind: int(s.get("priority", 0)) for kind, s in plan["services"].items()}
        # The services' overlay ($TANDEM_SCHED_CONFIG) may raise a priority: outrank that too.
        # A bad overlay is the services' to report (exit code 2 naming the key).
        if os.environ.get("TANDEM_SCHED_CONFIG"):
            with open(os.environ["TANDEM_SCHED_CONFIG"], encoding="utf-8") as handle:
                overlay = yaml.safe_load(handle) or {}
            policy = overlay.get("policy", policy)
            for kind, s in (overlay.get("services") or {}).items():
                if "priority" in (s or {}):
                    priorities[kind] = int(s["priority"])
        if policy != "fifo" or os.environ.get("TANDEM_SCHED_POLICY") == "other":
            return None
        priority = min(max(priorities.values()) + 1, 99)
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
        return priority
    except (ImportError, OSError, KeyError, TypeError, ValueError, AttributeError):
        return None


class Supervisor:
    def __init__(self, specs, final_on_success=()):
        """specs in start order; a clean exit of a service in final_on_success is never
        restarted (the plant's clean exit ends a run, whatever its policy says)."""
        self.services = [ServiceProcess(spec) for spec in specs]
        self.final_on_success = set(final_on_success)
        self.stopping = False

    def start_all(self, should_abort=lambda: False):
        """Start every service in order; OSError (cannot execute) propagates with the name."""
        for service in self.services:
            if should_abort():
                return
            try:
                service.start()
            except OSError as error:
                raise ServiceStartError(service.spec.name, service.spec.argv[0], error) from None

    def check(self, now=None):
        """Reap exited processes, decide restarts, run due restarts; return the new Exits."""
        now = time.monotonic() if now is None else now
        exits = []
        for service in self.services:
            if service.reap() is None:
                continue
            injected, service.injected = service.injected, None
            if injected == "restart" and not self.stopping:
                self.restart_now(service, now)  # whatever the policy says, without back-off
                restarting = True
            else:
                restarting = not self.stopping and self._wants_restart(service)
                if restarting:
                    service.status = "restarting"
                    service.restart_at = now + self._restart_delay(service, now)
            exits.append(Exit(service, restarting, injected))
        for service in self.services:
            if service.status == "restarting" and now >= service.restart_at and not self.stopping:
                service.restarts += 1
                if service.fault_restart:
                    service.fault_restarts += 1
                    service.fault_restart = False
                try:
                    service.start()
                except OSError as error:
                    raise ServiceStartError(service.spec.name, service.spec.argv[0],
                                            error) from None
        return exits

    def _wants_restart(self, service):
        if service.exit_code == 0 and service.spec.name in self.final_on_success:
            return False
        return service.spec.restart.allows(service.exit_code != 0,
                                           service.restarts - service.fault_restarts)

    def service(self, name):
        return next(service for service in self.services if service.spec.name == name)

    def restart_now(self, service, now=None):
        """Start a service that is not running again at the next check(), whatever its
        policy (a `restart:` fault); the restart is not counted against the policy."""
        service.status = "restarting"
        service.restart_at = time.monotonic() if now is None else now
        service.fault_restart = True

    @staticmethod
    def _restart_delay(service, now):
        if service.spec.restart.delay_s is not None:
            return service.spec.restart.delay_s
        # Back off like docker: double per quick failure, reset after a long enough run.
        if now - service.started_mono >= BACKOFF_RESET_AFTER_S:
            service.failures_in_a_row = 0
        delay = min(BACKOFF_MAX_S, BACKOFF_FIRST_S * 2 ** service.failures_in_a_row)
        service.failures_in_a_row += 1
        return delay

    def sample_dds(self, now=None):
        """Sample the maps of running services; True once every service has been sampled."""
        now = time.monotonic() if now is None else now
        for service in self.services:
            if service.status == "running" and not service.dds.done:
                service.dds.sample(service.pid, service.spec.vendor, now)
                if service.dds.done:
                    # Its middleware's threads exist by now (created with the participant).
                    service.scheduling = procinfo.scheduling(service.pid)
            elif service.status != "running":
                service.dds.done = True
        return all(service.dds.done for service in self.services)

    def running(self):
        return [service.spec.name for service in self.services if service.status == "running"]

    def records(self):
        return [service.record() for service in self.services]

    def stop_all(self):
        """Stop every process group (newest first); return the services that needed SIGKILL."""
        self.stopping = True
        for service in self.services:
            if service.status == "restarting":
                service.status = "exited"
        by_pid = {s.pid: s for s in reversed(self.services) if s.pid is not None}

        def reap_all():
            for service in by_pid.values():
                service.reap()

        def signalled(pgid, signum):
            by_pid[pgid].stopped_with = signum
            if by_pid[pgid].status == "running":
                by_pid[pgid].status = "stopping"

        killed = stop_process_groups(list(by_pid), reap=reap_all, on_signal=signalled)
        # A group counts as gone once its leader is a zombie, while the leader's other threads
        # may still be exiting (a many-threaded process with locked memory takes a moment): its
        # exit status is collectable only after. Wait for that, briefly, so that processes.json
        # has every exit code.
        deadline = time.monotonic() + EXIT_STATUS_WAIT_S
        for service in by_pid.values():
            if service.popen is not None and service.status in ("running", "stopping"):
                try:
                    service.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        reap_all()
        return [by_pid[pgid] for pgid in killed]


def stop_process_groups(pgids, reap=lambda: None, on_signal=lambda pgid, signum: None):
    """SIGINT each live group, wait up to 3 s, SIGTERM, 2 s, SIGKILL, 2 s.

    reap() collects exited children (a zombie leader still counts as a member otherwise).
    Returns the groups that needed SIGKILL."""
    killed = []
    for signum, wait_s in STOP_SEQUENCE:
        alive = _live(pgids, reap)
        if not alive:
            break
        for pgid in alive:
            _signal_group(pgid, signum)
            on_signal(pgid, signum)
            if signum == signal.SIGKILL:
                killed.append(pgid)
        deadline = time.monotonic() + wait_s
        while _live(pgids, reap) and time.monotonic() < deadline:
            time.sleep(POLL_S)
    return killed


def _live(pgids, reap):
    reap()
    groups = procinfo.live_process_groups()
    return [pgid for pgid in pgids if pgid in groups]


def _signal_group(pgid, signum):
    try:
        os.killpg(pgid, signum)
    except ProcessLookupError:
        pass


class ServiceStartError(RunFailure):
    def __init__(self, name, program, error):
        super().__init__(f"service '{name}' could not be started: {program}: {error.strerror}")
        self.name = name
