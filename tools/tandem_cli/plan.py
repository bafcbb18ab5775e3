"""From options and the compose file to a launch plan: for each service, in start order, the
exact argv, the environment additions, the DDS vendor, the restart policy and the log file."""

import json
import os
import subprocess
from dataclasses import asdict, dataclass

from . import options, paths
from .compose import RestartPolicy, load_compose, load_topic_grants
from .errors import UsageError

RECORDER = "recorder"  # the service `--record FILE` adds (docs/recording.md)
RECORDER_PROGRAM = "tandem-recorder"


@dataclass
class ServiceSpec:
    name: str
    argv: list
    env: dict  # added to the runner's own environment
    vendor: str
    restart: RestartPolicy
    log_path: str
    host: str | None = None  # --hosts: the host (network namespace) it runs on


@dataclass
class Plan:
    project: str
    domain: int
    compose_path: str
    out_dir: str
    plant: str
    services: list  # ServiceSpec, in start order

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        services = [ServiceSpec(**{**item, "restart": RestartPolicy(**item["restart"])})
                    for item in data["services"]]
        return cls(**{**data, "services": services})


def compose_path(args):
    return os.path.abspath(args.compose or paths.default_compose())


def build_plan(args, out_dir):
    """Validate everything a start needs, so that errors surface before any process runs."""
    mode = options.mode(args.mode)
    domain = options.domain_id(args.domain)
    default_vendor = options.default_vendor(args.dds)
    overrides = options.overrides(args.overrides)
    scenario = options.existing_file(args.scenario or os.environ.get("TANDEM_SCENARIO"),
                                     "--scenario" if args.scenario else "--scenario (or "
                                     "$TANDEM_SCENARIO)")
    params_source = "--params" if args.params else (
        "TANDEM_PARAMS" if os.environ.get("TANDEM_PARAMS") else "default --params")
    params = options.existing_file(args.params or os.environ.get("TANDEM_PARAMS")
                                   or paths.default_params(), params_source)
    run_env = {"TANDEM_SCENARIO": scenario, "TANDEM_OUT": out_dir, "TANDEM_PARAMS": params,
               "TANDEM_MODE": mode, "TANDEM_DOMAIN_ID": str(domain)}
    compose = load_compose(compose_path(args), {**os.environ, **run_env})
    record = getattr(args, "record", None)
    if record:
        if RECORDER in compose.services:
            raise UsageError(f"--record: the compose file already has a service named "
                             f"{RECORDER!r}")
        # Every service learns the recorder's name: its writers and the plant wait for it.
        run_env["TANDEM_RECORDER"] = RECORDER
    if getattr(args, "transport", None):
        run_env["TANDEM_TRANSPORT"] = args.transport
    vendors = options.vendors_of(args.dds_of, list(compose.services) + ([RECORDER] if record
                                                                        else []))
    secure_dir = _secure_dir(args, compose, vendors, default_vendor, domain)
    bin_dir = paths.bin_dir(args.invoked_as)
    specs = []
    if record:
        run_vendors = {name: vendors.get(name, default_vendor) for name in compose.services}
        specs.append(_recorder_spec(args, record, run_env, vendors.get(RECORDER, default_vendor),
                                    bin_dir, overrides, out_dir, domain, run_vendors))
    for name in compose.start_order():
        service = compose.services[name]
        vendor = vendors.get(name, default_vendor)
        argv = [executable(name, service.command[0], bin_dir), *service.command[1:],
                "--dds", vendor]
        for pair in overrides:
            argv += ["--set", pair]
        if args.log_level:
            argv += ["--log-level", args.log_level]
        if secure_dir:
            # The service finds its identity by its name: make it the compose name.
            argv += ["--secure", secure_dir]
            if "--name" not in service.command:
                argv += ["--name", name]
        env = {**run_env, **service.environment,
               "TANDEM_DOMAIN_ID": str(domain), "TANDEM_DDS": vendor}
        specs.append(ServiceSpec(name=name, argv=argv, env=env, vendor=vendor,
                                 restart=service.restart,
                                 log_path=os.path.join(out_dir, "logs", f"{name}.log")))
    return Plan(project=compose.project, domain=domain, compose_path=compose.path,
                out_dir=out_dir, plant=compose.plant(), services=specs)


def check_services(plan):
    """Every service's own command with --check, all at once, before any starts: the service
    resolves and validates its options, parameters and scenario as it would at start (the one
    validator, in C++) and exits 2 naming the first problem. A bad --set or scenario then
    refuses the run up front (exit 2) instead of failing it through the first service to start.
    A program that cannot be executed is left to the start, which reports it as it does."""
    checks = []
    for spec in plan.services:
        try:
            checks.append((spec, subprocess.Popen(spec.argv + ["--check"], env={**os.environ, **spec.env},
                                                  stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                                  stderr=subprocess.PIPE, text=True)))
        except OSError:
            continue
    refused = []
    for spec, proc in checks:
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            err = f"its --check did not finish within 60 s\n{err}"
        if proc.returncode != 0:
            lines = [line for line in err.splitlines() if line.strip()]
            refused.append((spec.name, proc.returncode, lines[-1] if lines else f"exit code {proc.returncode}"))
    if refused:
        name, code, message = refused[0]
        others = f" (and {len(refused) - 1} more service(s))" if len(refused) > 1 else ""
        raise UsageError(f"service '{name}' refuses its configuration{others}: {message}")


def _secure_dir(args, compose, vendors, default_vendor, domain):
    """--secure DIR checked before anything starts: one vendor, a keystore whose grants match
    the compose file's x-tandem blocks. None without --secure."""
    if not getattr(args, "secure", None):
        return None
    used = {vendors.get(name, default_vendor) for name in compose.services}
    if len(used) > 1:
        raise UsageError(
            "--secure with mixed DDS vendors is refused: the DDS Security handshake between "
            "Fast DDS 2.9 and Cyclone DDS fails (Fast DDS 2.9 encodes its key agreement "
            "value in a form Cyclone DDS cannot parse), so secure services of different "
            "vendors would never talk; run every service on one vendor (--dds fastdds or "
            "--dds cyclonedds, no --dds-of). See docs/security.md")
    from .keystore import DOMAIN_MAX, check_for_run  # only a secure run needs them
    if domain > DOMAIN_MAX:
        raise UsageError(f"--secure on domain {domain}: the keystore's documents cover domains "
                         f"0..{DOMAIN_MAX} (the most Cyclone DDS accepts in them)")
    secure_dir = os.path.abspath(args.secure)
    check_for_run(secure_dir, load_topic_grants(compose.path))
    return secure_dir


def _recorder_spec(args, record, run_env, vendor, bin_dir, overrides, out_dir, domain, run_vendors):
    """The recorder, started first: it is matched with every writer before the plant starts."""
    if record == options.RECORD_IN_OUT_DIR:
        record = os.path.join(out_dir, options.DEFAULT_RECORDING)
    path = os.path.abspath(record)   # the recorder creates missing directories
    if os.path.isdir(path):
        raise UsageError(f"--record {record!r}: is a directory; expected a file name")
    if os.path.splitext(path)[1] not in options.RECORDING_EXTENSIONS:
        raise UsageError(f"--record {record!r}: extension {os.path.splitext(path)[1]!r}: expected "
                         f".mcap (MCAP) or .db3 (rosbag2's SQLite layout)")
    argv = [executable(RECORDER, RECORDER_PROGRAM, bin_dir), "--params", run_env["TANDEM_PARAMS"],
            "--mode", run_env["TANDEM_MODE"], "--output", path, "--dds", vendor]
    for pair in overrides:
        argv += ["--set", pair]
    if args.log_level:
        argv += ["--log-level", args.log_level]
    # What the recording's metadata says about the run (the recorder adds the scenario's and the
    # parameters' text from TANDEM_SCENARIO and TANDEM_PARAMS).
    run_metadata = {"vendors": run_vendors, "overrides": list(overrides), "commit": paths.source_commit()}
    env = {**run_env, "TANDEM_DOMAIN_ID": str(domain), "TANDEM_DDS": vendor,
           "TANDEM_RUN_METADATA": json.dumps(run_metadata)}
    return ServiceSpec(name=RECORDER, argv=argv, env=env, vendor=vendor, restart=RestartPolicy(),
                       log_path=os.path.join(out_dir, "logs", f"{RECORDER}.log"))


def executable(service, program, bin_dir):
    """command[0] as a path: looked up in bin_dir unless it already names a path."""
    path = program if os.sep in program else os.path.join(bin_dir, program)
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        where = "is not an executable file" if os.sep in program else f"not found in {bin_dir}"
        raise UsageError(f"service '{service}': executable {program!r} {where} "
                         f"(build the project, or set TANDEM_BIN_DIR)")
    return os.path.abspath(path)


def prepare_out_dir(out_dir):
    """Create DIR and DIR/logs; an unusable directory is a usage error."""
    try:
        os.makedirs(os.path.join(out_dir, "logs"), exist_ok=True)
    except OSError as error:
        raise UsageError(f"--out {out_dir!r}: cannot create it: {error.strerror}") from None
    if not os.access(out_dir, os.W_OK):
        raise UsageError(f"--out {out_dir!r}: not writable")
