"""`tandem campaign`: fly a scenario once per (stage, fault kind, time, mode, vendor) cell and
judge every flight with one verdict (verdict.py); write campaign.json, campaign.md and
campaign.png (docs/failsafe.md, "Fault campaign").

Cells run in-process by default (`tandem-sim --mode MODE --fault SPEC`), --jobs at a time;
with --distributed as real processes (`tandem run --fault SPEC`, loopback profile, one DDS
domain per parallel job)."""

import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass

from . import compose, fault, options, paths, verdict
from .command import Subcommand
from .errors import UsageError
from .report import write_json

# Each stage's service and the topic it publishes (docs/topics.md). agent-K: any agent.
STAGE_TOPICS = {
    "force-bridge": "tandem/human_wrench",
    "admittance": "tandem/reference",
    "position-ctrl": "tandem/setpoint",
    "attitude-ctrl": "tandem/wrench_cmd",
    "allocator": "tandem/allocation",
}
AGENT_TOPIC = "tandem/rotor_cmd"
AGENT = re.compile(r"^agent-([1-9][0-9]*)$")
DEFAULT_STAGES = (*STAGE_TOPICS, "agent-1")
# The bus kinds' window: drop50 and corrupt last this long (sim time) from T, then the
# flight must recover; a window to the end of the mission would be the stage's loss, which
# kill already covers.
WINDOW_S = 2.0
KINDS = ("kill", "kill+restart", "stop0.2", "stop2", "delay5", "delay20", "drop50", "corrupt")
VENDOR_CHOICES = ("cyclonedds", "fastdds", "mixed")
# mixed: Fast DDS everywhere but the position controller and the allocator (README example).
MIXED = ("fastdds", {"position-ctrl": "cyclonedds", "allocator": "cyclonedds"})
IN_PROCESS = "in-process"
DEFAULT_EVERY_S = 5.0
DEFAULT_DOMAIN = 60
CELL_TIMEOUT_S = 900.0


def spec_for(stage, kind, t_s):
    """The fault spec of one cell, in the grammar of docs/runner.md."""
    topic = AGENT_TOPIC if AGENT.match(stage) else STAGE_TOPICS[stage]
    t = _plain(t_s)
    return {
        "kill": f"kill:{stage}@{t}",
        "kill+restart": f"restart:{stage}@{t}",
        "stop0.2": f"stop:{stage}@{t}+0.2",
        "stop2": f"stop:{stage}@{t}+2",
        "delay5": f"delay:{topic}@{t}=5",
        "delay20": f"delay:{topic}@{t}=20",
        "drop50": f"drop:{topic}@{t}+{_plain(WINDOW_S)}=0.5",
        "corrupt": f"corrupt:{topic}@{t}+{_plain(WINDOW_S)}",
    }[kind]


def _plain(number):
    return f"{number:.6f}".rstrip("0").rstrip(".")


@dataclass
class Cell:
    stage: str
    kind: str
    t_s: float
    mode: str
    vendor: str  # a --dds choice, or "in-process"
    spec: str = ""

    @property
    def name(self):
        return f"{self.mode}-{self.vendor}-{self.stage}-{self.kind}-t{_plain(self.t_s)}"


# ------------------------------------------------------------------------------- options

def configure(parser):
    parser.add_argument("--scenario", metavar="FILE", required=True, help="scenario file")
    parser.add_argument("--out", metavar="DIR", required=True,
                        help="output directory: campaign.json, campaign.md, campaign.png, "
                             "cells/ (one run directory per cell)")
    parser.add_argument("--stages", metavar="LIST", default=",".join(DEFAULT_STAGES),
                        help=f"stages to fault (default: {','.join(DEFAULT_STAGES)}; "
                             f"agent-K for any agent)")
    parser.add_argument("--kinds", metavar="LIST", default=",".join(KINDS),
                        help=f"fault kinds (default: all): {','.join(KINDS)}")
    when = parser.add_mutually_exclusive_group()
    when.add_argument("--times", metavar="GRID",
                      help="fault times in sim seconds: a list (5,10.5,20) or START:STOP:STEP "
                           "(STOP excluded), or both joined by ','")
    when.add_argument("--every", metavar="S", type=float,
                      help=f"a fault every S sim seconds: S, 2S, ... before the end "
                           f"(default: {DEFAULT_EVERY_S:g})")
    when.add_argument("--random", metavar="N", type=int,
                      help="N cells of random stage, kind and time (seeded by --seed)")
    parser.add_argument("--seed", metavar="S", type=int, default=0,
                        help="seed of --random and --sample (default 0)")
    parser.add_argument("--modes", metavar="LIST", default="lockstep",
                        help="lockstep,realtime (default: lockstep)")
    parser.add_argument("--dds", metavar="LIST",
                        help="with --distributed: vendors of the cells, "
                             "cyclonedds,fastdds,mixed (default: cyclonedds)")
    parser.add_argument("--distributed", action="store_true",
                        help="fly every cell on the distributed system (tandem run) instead "
                             "of in-process (tandem-sim)")
    parser.add_argument("--sample", metavar="N", type=int,
                        help="fly only N of the cells, picked with --seed")
    parser.add_argument("--jobs", metavar="J", type=int, default=2,
                        help="cells flown at once (default 2)")
    parser.add_argument("--params", metavar="FILE", help="parameter file for every cell")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        dest="overrides", help="parameter override for every cell (repeatable)")
    parser.add_argument("--domain", metavar="N",
                        help=f"with --distributed: the first DDS domain id; job j uses N + j "
                             f"(default {DEFAULT_DOMAIN})")
    parser.add_argument("--timeout-s", metavar="S", type=options.positive_seconds,
                        default=CELL_TIMEOUT_S,
                        help=f"wall-time limit of one cell (default {CELL_TIMEOUT_S:g})")
    parser.add_argument("--quiet", action="store_true", help="no line per cell")


def _list(text, allowed, source):
    items = [item.strip() for item in (text or "").split(",") if item.strip()]
    if not items:
        raise UsageError(f"{source} {text!r}: expected a comma-separated list")
    for item in items:
        if allowed is not None and item not in allowed:
            raise UsageError(f"{source} {text!r}: unknown {item!r}; expected some of "
                             f"{', '.join(allowed)}")
    if len(set(items)) != len(items):
        raise UsageError(f"{source} {text!r}: an entry is given twice")
    return items


def stages_of(text, agents):
    """--stages as a list; agent-K must be an agent of the compose file."""
    stages = _list(text, None, "--stages")
    for stage in stages:
        if stage in STAGE_TOPICS:
            continue
        if AGENT.match(stage):
            if stage not in agents:
                raise UsageError(f"--stages: {stage!r} is not an agent of the system; agents "
                                 f"are: {', '.join(agents)}")
            continue
        raise UsageError(f"--stages: unknown stage {stage!r}; stages are: "
                         f"{', '.join(STAGE_TOPICS)}, agent-K (K = 1..{len(agents)})")
    return stages


def times_of(args, duration_s):
    """The grid of fault times (sim seconds), from --times or --every."""
    if args.times is not None:
        found = []
        for part in args.times.split(","):
            part = part.strip()
            if not part:
                continue
            if ":" in part:
                pieces = part.split(":")
                numbers = [_seconds(p, "--times", args.times) for p in pieces]
                if len(numbers) != 3 or numbers[2] <= 0 or numbers[1] <= numbers[0]:
                    raise UsageError(f"--times {args.times!r}: {part!r}: expected START:STOP:"
                                     f"STEP with STOP > START and STEP > 0")
                start, stop, step = numbers
                count = int(math.floor((stop - start) / step - 1e-9)) + 1
                found += [round(start + i * step, 6) for i in range(count)]
            else:
                found.append(_seconds(part, "--times", args.times))
        if not found:
            raise UsageError(f"--times {args.times!r}: no time given")
    else:
        every = DEFAULT_EVERY_S if args.every is None else args.every
        if not every > 0 or not math.isfinite(every):
            raise UsageError(f"--every {args.every!r}: expected a positive number of seconds")
        found = [round(k * every, 6) for k in range(1, int(duration_s / every) + 1)
                 if k * every < duration_s - 1e-9]
    for t in found:
        if t >= duration_s:
            raise UsageError(f"--times: {t:g} s is not before the end of the scenario "
                             f"({duration_s:g} s)")
    return sorted(set(found))


def _seconds(text, source, whole):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0:
        raise UsageError(f"{source} {whole!r}: {text!r} is not a number of seconds >= 0")
    return value


def build_cells(args, duration_s, agents):
    """Every cell of the campaign, in a stable order (sampled if --sample)."""
    stages = stages_of(args.stages, agents)
    kinds = _list(args.kinds, KINDS, "--kinds")
    modes = _list(args.modes, options.MODES, "--modes")
    if args.distributed:
        vendors = _list(args.dds or "cyclonedds", VENDOR_CHOICES, "--dds")
    else:
        if args.dds is not None:
            raise UsageError("--dds chooses the vendors of --distributed cells; in-process "
                             "cells use no DDS")
        vendors = [IN_PROCESS]
    rng = random.Random(args.seed)
    cells = []
    if args.random is not None:
        if args.random <= 0:
            raise UsageError(f"--random {args.random}: expected a positive number of cells")
        for _ in range(args.random):
            t_s = round(rng.uniform(0.0, duration_s), 2)
            t_s = min(t_s, duration_s - 0.01)
            cells.append(Cell(rng.choice(stages), rng.choice(kinds), t_s, rng.choice(modes),
                              rng.choice(vendors)))
    else:
        times = times_of(args, duration_s)
        cells = [Cell(stage, kind, t_s, mode, vendor)
                 for mode in modes for vendor in vendors for kind in kinds
                 for stage in stages for t_s in times]
    if args.sample is not None:
        if args.sample <= 0:
            raise UsageError(f"--sample {args.sample}: expected a positive number of cells")
        if args.sample < len(cells):
            keep = sorted(rng.sample(range(len(cells)), args.sample))
            cells = [cells[i] for i in keep]
    for cell in cells:
        cell.spec = spec_for(cell.stage, cell.kind, cell.t_s)
    return cells


# ----------------------------------------------------------------------------- flying

class Children:
    """The cells' process groups, so that an interrupt stops them all."""

    def __init__(self):
        self.lock = threading.Lock()
        self.running = set()
        self.stopping = False

    def run(self, argv, log_path, timeout_s, env=None):
        with self.lock:
            if self.stopping:
                return None, "interrupted"
            with open(log_path, "w", encoding="utf-8") as log:
                try:
                    child = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log,
                                             stderr=subprocess.STDOUT, start_new_session=True,
                                             env=env)
                except OSError as error:
                    # The cell did not fly (e.g. its executable is being rebuilt): unsafe.
                    return None, f"cannot start {argv[0]}: {error.strerror}"
            self.running.add(child)
        try:
            return child.wait(timeout=timeout_s), None
        except subprocess.TimeoutExpired:
            _stop_group(child)
            return child.wait(), f"timed out after {timeout_s:g} s of wall time"
        finally:
            with self.lock:
                self.running.discard(child)

    def stop_all(self):
        with self.lock:
            self.stopping = True
            children = list(self.running)
        for child in children:
            _stop_group(child)


def _stop_group(child):
    """SIGINT (tandem run stops its services on it), then SIGKILL after 10 s."""
    for signum, wait_s in ((signal.SIGINT, 10.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(child.pid, signum)
        except ProcessLookupError:
            return
        try:
            child.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def cell_command(cell, context, domain):
    if not cell_is_distributed(cell):
        argv = [context["sim"], "--scenario", context["scenario"], "--out", None, "--quiet",
                "--mode", cell.mode, "--fault", cell.spec]
        if context["params"]:
            argv += ["--params", context["params"]]
        for pair in context["overrides"]:
            argv += ["--set", pair]
        return argv
    argv = [context["tandem"], "run", "--scenario", context["scenario"], "--out", None,
            "--mode", cell.mode, "--fault", cell.spec, "--quiet", "--domain", str(domain),
            # The run stops itself (and its services) before the cell's own limit.
            "--timeout-s", _plain(max(10.0, context["timeout_s"] - 20.0))]
    if cell.vendor == "mixed":
        default, per_service = MIXED
        argv += ["--dds", default]
        for service, vendor in per_service.items():
            argv += ["--dds-of", f"{service}={vendor}"]
    else:
        argv += ["--dds", cell.vendor]
    if context["params"]:
        argv += ["--params", context["params"]]
    for pair in context["overrides"]:
        argv += ["--set", pair]
    return argv


def cell_is_distributed(cell):
    return cell.vendor != IN_PROCESS


def fly(cell, context, children, domains):
    run_dir = os.path.join(context["out"], "cells", cell.name)
    os.makedirs(run_dir, exist_ok=True)
    domain = domains.get() if cell_is_distributed(cell) else None
    started = time.monotonic()
    try:
        argv = cell_command(cell, context, domain)
        argv[argv.index(None)] = run_dir
        env = dict(os.environ)
        # Loopback only, whatever the caller's environment says (docs/deployment.md).
        for key in ("TANDEM_NETWORK_PROFILE", "TANDEM_NETWORK_INTERFACE"):
            env.pop(key, None)
        exit_code, problem = children.run(argv, os.path.join(run_dir, "campaign-cell.log"),
                                          context["timeout_s"], env)
    finally:
        if domain is not None:
            domains.put(domain)
    return judge(cell, run_dir, exit_code, problem, context["duration_s"],
                 time.monotonic() - started, argv, context["baselines"].get(cell.mode))


def fly_baseline(mode, context, children):
    """The scenario flown without a fault, in process, in `mode`: the path the person
    guides, against which a failsafe that follows the person is judged (verdict.py). Its
    trajectory's columns; a UsageError if it cannot be flown."""
    run_dir = os.path.join(context["out"], f"baseline-{mode}")
    os.makedirs(run_dir, exist_ok=True)
    argv = [context["sim"], "--scenario", context["scenario"], "--out", run_dir, "--quiet",
            "--mode", mode]
    if context["params"]:
        argv += ["--params", context["params"]]
    for pair in context["overrides"]:
        argv += ["--set", pair]
    exit_code, problem = children.run(argv, os.path.join(run_dir, "campaign-cell.log"),
                                      context["timeout_s"], dict(os.environ))
    if exit_code != 0 or problem:
        raise UsageError(f"the fault-free baseline ({' '.join(argv)}) did not fly: "
                         f"{problem or f'exit code {exit_code}'}; see {run_dir}")
    return verdict.read_trajectory(os.path.join(run_dir, "trajectory.csv"))


def judge(cell, run_dir, exit_code, problem, duration_s, wall_s=None, argv=None, baseline=None):
    """The record of one flown cell (campaign.json `cells`)."""
    summary = _read_json(os.path.join(run_dir, "summary.json"))
    trajectory = os.path.join(run_dir, "trajectory.csv")
    try:
        columns = verdict.read_trajectory(trajectory)
    except OSError:
        columns = None
    result = verdict.verdict(summary or {}, columns, exit_code, duration_s, baseline)
    if problem:
        result["safe"] = False
        result["verdict"] = "unsafe"
        result["failed"] = ["ended", *[f for f in result["failed"] if f != "ended"]]
        result["reasons"].insert(0, f"ended: {problem}")
    record = {**asdict(cell), "requested_t_s": cell.t_s, **result, "exit_code": exit_code,
              "run_dir": run_dir, "wall_s": wall_s, "command": argv}
    record.pop("t_s")
    found = _fault_record(summary, cell.spec)
    record["figures"] = {**record["figures"],
                         "effective_t_s": found.get("effective_t_s"),
                         "detected_t_s": found.get("detected_t_s"),
                         "detection_latency_s": found.get("detection_latency_s")}
    record["score"] = (verdict.score(record["figures"]) if result["safe"]
                       else max(verdict.score(record["figures"]) or 0.0, 1.0))
    return record


def _fault_record(summary, spec):
    faults = (summary or {}).get("faults")
    if not isinstance(faults, list):
        return {}
    dicts = [entry for entry in faults if isinstance(entry, dict)]
    for entry in dicts:
        if spec in (entry.get("spec"), entry.get("canonical")):
            return entry
    return dicts[0] if len(dicts) == 1 else {}


def _read_json(path):
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


class DomainPool:
    def __init__(self, first, count):
        self.lock = threading.Lock()
        self.free = list(range(first, first + count))

    def get(self):
        with self.lock:
            return self.free.pop(0)

    def put(self, domain):
        with self.lock:
            self.free.append(domain)


# ------------------------------------------------------------------------------ run

def _interrupt(signum, frame):
    raise KeyboardInterrupt


def scenario_duration(path):
    document = compose.read_yaml(path)
    duration = document.get("duration_s") if isinstance(document, dict) else None
    if not isinstance(duration, (int, float)) or not duration > 0:
        raise UsageError(f"--scenario {path!r}: no positive duration_s")
    return float(duration)


def check_sim(sim):
    """tandem-sim must have the in-process fault options (--mode, --fault)."""
    if not os.access(sim, os.X_OK):
        raise UsageError(f"{sim} not found: build the project (or fly the cells with "
                         f"--distributed)")
    done = subprocess.run([sim, "--help"], capture_output=True, text=True, timeout=60,
                          check=False)
    missing = [option for option in ("--fault", "--mode") if option not in done.stdout]
    if missing:
        raise UsageError(f"{sim} has no {' and no '.join(missing)} option (in-process fault "
                         f"simulation): update it, or fly the cells with --distributed")


def run(args):
    scenario = options.existing_file(args.scenario, "--scenario")
    params = options.existing_file(args.params, "--params") if args.params else None
    overrides = options.overrides(args.overrides)
    duration_s = scenario_duration(scenario)
    # The agents of the system (deploy/compose.yaml) are the agent-K a cell may name.
    document = compose.read_yaml(paths.default_compose())
    agents = [name for name in (document.get("services") or {}) if AGENT.match(str(name))]
    cells = build_cells(args, duration_s, agents)
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: expected at least 1")
    bin_dir = paths.bin_dir(args.invoked_as)
    context = {"scenario": scenario, "params": params, "overrides": overrides,
               "duration_s": duration_s, "out": os.path.abspath(args.out),
               "timeout_s": args.timeout_s, "sim": os.path.join(bin_dir, "tandem-sim"),
               "tandem": os.path.abspath(args.invoked_as)}
    domain = options.domain_id(args.domain if args.domain is not None else str(DEFAULT_DOMAIN))
    if args.distributed and domain + args.jobs - 1 > options.MAX_DOMAIN_ID:
        raise UsageError(f"--domain {domain} with --jobs {args.jobs}: the domains "
                         f"{domain}..{domain + args.jobs - 1} exceed {options.MAX_DOMAIN_ID}")
    # The grammar's own check of every spec, once (tandem-faultspec).
    fault.parse_specs(sorted({cell.spec for cell in cells}))
    # The baselines fly in process, for distributed campaigns too.
    check_sim(context["sim"])
    try:
        os.makedirs(os.path.join(context["out"], "cells"), exist_ok=True)
    except OSError as error:
        raise UsageError(f"--out {args.out!r}: cannot create it: {error.strerror}") from None

    children, domains = Children(), DomainPool(domain, args.jobs)
    context["baselines"] = {mode: fly_baseline(mode, context, children)
                            for mode in sorted({cell.mode for cell in cells})}
    records = [None] * len(cells)
    done = [0]
    lock = threading.Lock()

    def one(index):
        record = fly(cells[index], context, children, domains)
        records[index] = record
        with lock:
            done[0] += 1
            if not args.quiet:
                mark = "safe  " if record["safe"] else "UNSAFE"
                why = "" if record["safe"] else "  " + "; ".join(record["reasons"][:2])
                print(f"[{done[0]}/{len(cells)}] {mark} {cells[index].name}{why}", flush=True)

    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(one, i) for i in range(len(cells))]
            try:
                for future in futures:
                    future.result()
            except KeyboardInterrupt:
                children.stop_all()
                for future in futures:
                    future.cancel()
                raise
    finally:
        signal.signal(signal.SIGTERM, previous)

    from . import campaign_report  # matplotlib only when the cells are flown
    report = campaign_report.write(context["out"], records, {
        "scenario": scenario, "duration_s": duration_s, "distributed": args.distributed,
        "window_s": WINDOW_S, "seed": args.seed, "overrides": overrides, "params": params,
        "limits": {"max_tilt_deg": verdict.MAX_TILT_DEG,
                   "max_touchdown_mps": verdict.MAX_TOUCHDOWN_MPS,
                   "max_deviation_m": verdict.MAX_DEVIATION_M,
                   "max_error_m": verdict.MAX_ERROR_M}})
    safe = sum(1 for record in records if record["safe"])
    unsafe = len(records) - safe
    print(f"tandem campaign: {safe} of {len(records)} cells safe, {unsafe} unsafe "
          f"({report['markdown']})", file=sys.stderr if unsafe else sys.stdout)
    return 0 if unsafe == 0 else 1


COMMAND = Subcommand(configure=configure, run=run,
                     description="Fly a scenario under every fault of a grid (stage x kind x "
                                 "time x mode x vendor) and judge each flight: safe or not "
                                 "(docs/failsafe.md, 'Fault campaign'). Exit 0 when every "
                                 "cell is safe, 1 when one is not, 2 on a usage error.")
