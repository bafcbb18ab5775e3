"""Fault injection: parse and validate fault specs, and fire the process-level ones.

Grammar (docs/runner.md, "Fault injection"):

    kill:SERVICE@T         SIGKILL to the service's process group at sim time T
    stop:SERVICE@T+D       SIGSTOP at sim time T, SIGCONT D seconds of wall time later
    restart:SERVICE@T      SIGTERM, wait for the exit, start again (whatever the policy)
    delay:TOPIC@T=MS       bus level: passed to the services in TANDEM_FAULTS
    drop:TOPIC@T+D=P       bus level
    corrupt:TOPIC@T+D      bus level
    netem:HOST@T=MS[,jitter=MS][,loss=PCT]   link (--hosts): tc netem on the host's link
    partition:HOST@T+D     link (--hosts): the host's link down for D seconds (wall time)

T and D are seconds: `12`, `12.5`, `1e1` or `12s`. For `tandem chaos`, `@now` or no `@T` at
all means immediately. The grammar has one parser, the bus layer's (bus::parse_fault_spec in
common/bus/src/faults.cpp), run here as `tandem-faultspec` once per command with every spec;
this module adds what the parser cannot know (services, hosts, which kinds a command takes)
and fires the faults.

Sim time is read from the file the plant keeps replacing (TANDEM_SIM_CLOCK_FILE): polling a
small file every few milliseconds is the only coupling the runner needs with the plant, and
it works the same whether the plant is a child of `run` or of the `up` supervisor."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from . import paths
from .errors import UsageError

CLOCK_FILE_NAME = ".sim_clock"
CLOCK_ENV = "TANDEM_SIM_CLOCK_FILE"
FAULTS_ENV = "TANDEM_FAULTS"
CLOCK_POLL_S = 0.005  # while faults are pending: fires within ~5 ms of the clock reaching T
# A `restart:` target that ignores SIGTERM this long gets SIGKILL: the fault asks for a new
# process, and a service that cannot be terminated must not stall it forever.
RESTART_KILL_AFTER_S = 5.0


@dataclass(frozen=True)
class Kind:
    name: str
    process: bool  # fired by the runner on a service (else bus or link)
    duration: bool  # takes +D
    value: str = ""  # what =VALUE is ("MS", "P"), or "" when it takes none
    link: bool = False  # fired by the runner on a host's link (needs --hosts)

    @property
    def bus(self):
        """Passed to the services' bus layer in TANDEM_FAULTS."""
        return not self.process and not self.link

    def form(self):
        target = "SERVICE" if self.process else "HOST" if self.link else "TOPIC"
        return (f"{self.name}:{target}@T" + ("+D" if self.duration else "")
                + (f"={self.value}" if self.value else ""))


KINDS = {kind.name: kind for kind in (
    Kind("kill", process=True, duration=False),
    Kind("stop", process=True, duration=True),
    Kind("restart", process=True, duration=False),
    Kind("delay", process=False, duration=False, value="MS"),
    Kind("drop", process=False, duration=True, value="P"),
    Kind("corrupt", process=False, duration=True),
    Kind("netem", process=False, duration=False, value="MS[,jitter=MS][,loss=PCT]", link=True),
    Kind("partition", process=False, duration=True, link=True),
)}
PROCESS_KINDS = tuple(name for name, kind in KINDS.items() if kind.process)
LINK_KINDS = tuple(name for name, kind in KINDS.items() if kind.link)

FAULTSPEC = "tandem-faultspec"
FAULTSPEC_ENV = "TANDEM_FAULTSPEC"


@dataclass(frozen=True)
class Fault:
    kind: str
    target: str  # topics in full (the parser reads `state` as `tandem/state`)
    t_s: float | None  # sim time; None: immediately (`tandem chaos ...@now`)
    duration_s: float | None = None
    value: float | None = None  # delay, netem: milliseconds; drop: probability
    spec: str = ""  # as written
    options: tuple = ()  # netem: (("jitter", ms), ("loss", percent)) as given
    canonical_text: str = ""  # the parser's canonical form

    @property
    def process(self):
        return KINDS[self.kind].process

    @property
    def link(self):
        return KINDS[self.kind].link

    @property
    def by_runner(self):
        """Fired by the runner (process and link kinds), not by the services."""
        return not KINDS[self.kind].bus

    def option(self, name):
        return dict(self.options).get(name)

    def canonical(self):
        """The spec with plain decimal numbers (seconds, milliseconds, probability), no units,
        the topic in full: the form TANDEM_FAULTS carries (tandem-faultspec's `canonical`)."""
        return self.canonical_text


def _plain(number):
    """A number for a message, in fixed notation: 1.5, 0.25."""
    return f"{number:.6f}".rstrip("0").rstrip(".")


def grammar():
    return ", ".join(kind.form() for kind in KINDS.values())


def parser_path():
    """The grammar's one parser, tandem-faultspec (the bus layer's bus::parse_fault_spec):
    $TANDEM_FAULTSPEC, else beside the services ($TANDEM_BIN_DIR or beside the invoked
    `tandem`), else <repo>/build/bin, else PATH."""
    explicit = os.environ.get(FAULTSPEC_ENV)
    if explicit:
        return explicit
    candidates = [os.path.join(paths.bin_dir(sys.argv[0] or "."), FAULTSPEC),
                  os.path.join(paths.REPO_DIR, "build", "bin", FAULTSPEC)]
    for candidate in candidates:
        if os.access(candidate, os.X_OK):
            return candidate
    found = shutil.which(FAULTSPEC)
    if found:
        return found
    raise UsageError(f"cannot check fault specs: {FAULTSPEC} (the fault grammar's parser) is "
                     f"not in {' or '.join(os.path.dirname(c) for c in candidates)} nor on PATH; "
                     f"build the project or set ${FAULTSPEC_ENV}")


def parse_specs(texts, allow_now=False, dt_s=None):
    """Every spec parsed by tandem-faultspec in one call: its JSON records, in order.

    A bad spec: UsageError with the parser's message (it names the spec, the wrong part and the
    expected form) and the index of the spec as its `index` attribute."""
    texts = list(texts)
    if not texts:
        return []
    command = [parser_path()]
    if allow_now:
        command.append("--allow-now")
    if dt_s is not None:
        command += ["--dt", repr(float(dt_s))]
    # "--" so that a spec cannot be read as an option.
    try:
        done = subprocess.run(command + ["--", *texts], capture_output=True, text=True,
                              timeout=60, check=False)
    except OSError as error:
        raise UsageError(f"cannot run {command[0]}: {error.strerror}") from None
    if done.returncode == 0:
        try:
            return json.loads(done.stdout)["faults"]
        except (ValueError, KeyError, TypeError):
            raise UsageError(f"{command[0]} printed no plan: {done.stdout[:200]!r}") from None
    error = None
    for line in done.stdout.splitlines():
        try:
            error = json.loads(line)
        except ValueError:
            continue
    message = (error or {}).get("error") or (done.stderr.strip().splitlines() or ["?"])[-1]
    problem = UsageError(message)
    problem.index = (error or {}).get("index")
    raise problem


def parse(text, services, source="--fault", allow_now=False, process_only=False, hosts=None):
    """One spec as a Fault; a UsageError naming source, the spec and the expected form.

    hosts: the host names of --hosts (None: no hosts, so no link faults)."""
    return parse_all([text], services, source, allow_now, process_only, hosts)[0]


def parse_all(texts, services, source="--fault", allow_now=False, process_only=False,
              hosts=None):
    """The specs as Faults: the grammar is tandem-faultspec's (one subprocess for all of
    them); here only what the parser cannot know: the services of the compose file, the hosts
    of --hosts, and which kinds the command takes."""
    texts = list(texts)
    try:
        records = parse_specs(texts, allow_now=allow_now)
    except UsageError as error:
        raise UsageError(f"{source}: {error}") from None
    return [_checked(text, record, services, source, process_only, hosts)
            for text, record in zip(texts, records)]


def _checked(text, record, services, source, process_only, hosts):
    where = f"{source} {text.strip()!r}"
    name = record["kind"]
    kind = KINDS[name]
    if process_only and not kind.process:
        what = ("a link fault, which needs the hosts of 'tandem run --hosts'" if kind.link else
                "a bus-level fault, which the services apply from TANDEM_FAULTS when they start")
        raise UsageError(f"{where}: {name!r} is {what}: give it to 'tandem run --fault'; "
                         f"here the kinds are: {', '.join(PROCESS_KINDS)}")
    if kind.link and hosts is None:
        raise UsageError(f"{where}: {name!r} is a link fault between hosts: it needs "
                         f"--hosts FILE (without hosts there are no links)")
    target = record["target"]
    if kind.process and target not in services:
        raise UsageError(f"{where}: unknown service {target!r}; services are: "
                         f"{', '.join(services)}")
    if kind.link and target not in hosts:
        raise UsageError(f"{where}: unknown host {target!r}; hosts are: {', '.join(hosts)}")
    options = tuple((key, record[field]) for key, field in (("jitter", "jitter_ms"),
                                                             ("loss", "loss_percent"))
                    if record.get(field) is not None)
    return Fault(kind=name, target=target, t_s=record["t_s"],
                 duration_s=record["duration_s"] if kind.duration else None,
                 value=record["value"], spec=text.strip(), options=options,
                 canonical_text=record["canonical"])


def bus_env(faults):
    """The TANDEM_FAULTS value for the bus-level faults, or None when there are none."""
    bus = [fault.canonical() for fault in faults if not fault.by_runner]
    return ";".join(bus) if bus else None


def read_clock(path):
    """The sim time in the clock file, or None while it is missing or not a number."""
    if not path:
        return None
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read(64)
    except OSError:
        return None
    try:
        value = float(text.strip())
    except ValueError:
        return None
    return value if math.isfinite(value) else None


class Entry:
    """One fault and what became of it: pending, fired, skipped, passed (bus), not fired."""

    def __init__(self, fault, tag=None):
        self.fault = fault
        self.tag = tag  # groups the faults of one `tandem chaos` request
        self.status = "pending" if fault.by_runner else "passed"
        self.fired_t_s = None
        self.wall_time = None
        self.detail = ("passed to every service in TANDEM_FAULTS (applied by their bus layer)"
                       if not fault.by_runner else "")

    def record(self):
        """The public form (summary.json `faults`)."""
        fault = self.fault
        return {"kind": fault.kind, "target": fault.target, "t_s": fault.t_s,
                "fired_t_s": self.fired_t_s, "wall_time": self.wall_time,
                "detail": self.detail, "spec": fault.canonical()}

    def state_record(self):
        """The public form plus what `tandem chaos` waits on."""
        return {**self.record(), "status": self.status, "request": self.tag}


class Injector:
    """Fires the process-level faults on the services of a Supervisor, by sim time.

    Single-threaded like the supervisor: the caller's loop calls wait() instead of sleeping."""

    def __init__(self, supervisor, clock_path, faults=(), log=lambda message: None,
                 network=None):
        self.supervisor = supervisor
        self.network = network  # netns.Network of --hosts, for the link faults
        self.log_dir = None  # where a link fault's helper logs (the run's logs/)
        self.clock_path = clock_path
        self.log = log
        self.entries = []
        self.clock_seen = None  # the last sim time read
        self._resume = []  # (wall deadline, entry, pid) of stopped groups awaiting SIGCONT
        self._restarts = []  # (entry, service, old pid, SIGKILL deadline) awaiting the exit
        self.add(faults)

    def add(self, faults, tag=None):
        self.entries.extend(Entry(fault, tag) for fault in faults)

    def busy(self):
        return bool(self._resume or self._restarts
                    or any(entry.status == "pending" for entry in self.entries))

    def wait(self, seconds):
        """Sleep for seconds, firing due faults meanwhile (every CLOCK_POLL_S while busy)."""
        deadline = time.monotonic() + seconds
        while True:
            self.poll()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            time.sleep(min(remaining, CLOCK_POLL_S) if self.busy() else remaining)

    def poll(self):
        now = time.monotonic()
        pending = [entry for entry in self.entries if entry.status == "pending"]
        if pending:
            self._read_clock()
        for entry in pending:
            due = entry.fault.t_s is None or (self.clock_seen is not None
                                              and self.clock_seen >= entry.fault.t_s)
            if due:
                self._fire(entry, now)
        self._resume_due(now)
        self._follow_restarts(now)

    def _read_clock(self):
        clock = read_clock(self.clock_path)
        if clock is not None:  # a missing file (between plant restarts) keeps the last value
            self.clock_seen = clock

    def _fire(self, entry, now):
        fault = entry.fault
        entry.wall_time = time.time()
        when = "" if self.clock_seen is None else f" at sim t={self.clock_seen:.3f} s"
        if fault.link:
            self._fire_link(entry, now, when)
            return
        service = self.supervisor.service(fault.target)
        if fault.kind == "restart" and service.status not in ("running", "stopping"):
            # Not running (exited, or waiting for a policy restart): start it now.
            self.supervisor.restart_now(service)
            self._mark(entry, f"was {service.status}; started again")
            self.log(f"fault {fault.spec}: {fault.target} was not running; starting it{when}")
            return
        if service.status != "running":
            entry.status = "skipped"
            entry.detail = f"skipped: {fault.target} was not running ({service.status})"
            self.log(f"fault {fault.spec}: {entry.detail}")
            return
        pid = service.pid
        if fault.kind == "kill":
            service.injected = "kill"
            _signal_group(pid, signal.SIGKILL)
            self._mark(entry, f"SIGKILL to pid {pid}")
        elif fault.kind == "stop":
            _signal_group(pid, signal.SIGSTOP)
            self._resume.append((now + fault.duration_s, entry, pid))
            self._mark(entry, f"SIGSTOP to pid {pid} for {_plain(fault.duration_s)} s "
                              f"(wall time)")
        elif fault.kind == "restart":
            service.injected = "restart"
            _signal_group(pid, signal.SIGTERM)
            if any(stopped_pid == pid for _, _, stopped_pid in self._resume):
                _signal_group(pid, signal.SIGCONT)  # a stopped process cannot act on SIGTERM
            self._restarts.append((entry, service, pid, now + RESTART_KILL_AFTER_S))
            self._mark(entry, f"SIGTERM to pid {pid}")
        self.log(f"fault {fault.spec}: {entry.detail}{when}")

    def _fire_link(self, entry, now, when):
        fault, network = entry.fault, self.network
        if fault.kind == "netem":
            applied = network.set_netem(fault.target, _plain(fault.value),
                                        fault.option("jitter") and _plain(fault.option("jitter")),
                                        fault.option("loss") and _plain(fault.option("loss")),
                                        log_dir=self.log_dir)
            self._mark(entry, applied)
        else:
            network.set_link(fault.target, up=False)
            self._resume.append((now + fault.duration_s, entry, None))
            self._mark(entry, f"link of {fault.target} down for {_plain(fault.duration_s)} s "
                              f"(wall time)")
        self.log(f"fault {fault.spec}: {entry.detail}{when}")

    def _mark(self, entry, detail):
        entry.status = "fired"
        entry.fired_t_s = self.clock_seen
        entry.detail = detail

    def _resume_due(self, now):
        for item in [item for item in self._resume if now >= item[0]]:
            _, entry, pid = item
            self._resume.remove(item)
            if entry.fault.link:
                self.network.set_link(entry.fault.target, up=True)
                entry.detail += "; link up"
                self.log(f"fault {entry.fault.spec}: link of {entry.fault.target} up")
                continue
            _signal_group(pid, signal.SIGCONT)
            entry.detail += "; SIGCONT"
            self.log(f"fault {entry.fault.spec}: SIGCONT to pid {pid}")

    def _follow_restarts(self, now):
        for item in list(self._restarts):
            entry, service, old_pid, kill_at = item
            if service.pid != old_pid:
                self._restarts.remove(item)
                entry.detail += f"; restarted as pid {service.pid}"
                self.log(f"fault {entry.fault.spec}: restarted as pid {service.pid}")
            elif service.status in ("exited", "stopped") or self.supervisor.stopping:
                self._restarts.remove(item)  # the runner is stopping: no new process
            elif now >= kill_at and service.status == "running":
                _signal_group(old_pid, signal.SIGKILL)
                entry.detail += f"; SIGKILL after {RESTART_KILL_AFTER_S:g} s"
                self._restarts[self._restarts.index(item)] = (entry, service, old_pid,
                                                               float("inf"))

    def release(self):
        """Before stopping everything: resume every stopped group (a stopped process would
        not act on SIGINT/SIGTERM and could only be SIGKILLed), and note what never fired."""
        for _, entry, pid in self._resume:
            if entry.fault.link:
                self.network.set_link(entry.fault.target, up=True)
                entry.detail += "; link up (early: stopping)"
                continue
            _signal_group(pid, signal.SIGCONT)
            entry.detail += "; SIGCONT (early: stopping)"
        self._resume = []
        self._read_clock()
        for entry in self.entries:
            if entry.status == "pending":
                entry.status = "not fired"
                if self.clock_seen is None:
                    entry.detail = (f"not fired: the sim clock file {self.clock_path} never "
                                    f"appeared")
                else:
                    entry.detail = f"not fired: sim time reached only {self.clock_seen:.3f} s"

    def records(self):
        return [entry.record() for entry in self.entries]

    def state_records(self):
        return [entry.state_record() for entry in self.entries]


def _signal_group(pgid, signum):
    try:
        os.killpg(pgid, signum)
    except ProcessLookupError:
        pass


def prepare(plan, clock_path, faults=()):
    """Give every service of plan TANDEM_SIM_CLOCK_FILE (and TANDEM_FAULTS when there are
    bus-level faults), and remove a clock file left by an earlier run in the same place:
    its final time would fire every fault at once."""
    bus = bus_env(faults)
    for spec in plan.services:
        spec.env[CLOCK_ENV] = clock_path
        if bus is not None:
            spec.env[FAULTS_ENV] = bus
    try:
        os.unlink(clock_path)
    except FileNotFoundError:
        pass
    except OSError as error:
        raise UsageError(f"cannot remove the stale sim clock file {clock_path!r}: "
                         f"{error.strerror}") from None


def clock_path_of(plan):
    """The clock file the services of plan were given (see prepare())."""
    for spec in plan.services:
        if CLOCK_ENV in spec.env:
            return spec.env[CLOCK_ENV]
    return None
