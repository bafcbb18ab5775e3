"""From options and the compose file to a launch plan: for each service, in start order, the
exact argv, the environment additions, the DDS vendor, the restart policy and the log file."""

import os
from dataclasses import asdict, dataclass

from . import options, paths
from .compose import RestartPolicy, load_compose
from .errors import UsageError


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
    vendors = options.vendors_of(args.dds_of, list(compose.services))
    bin_dir = paths.bin_dir(args.invoked_as)
    specs = []
    for name in compose.start_order():
        service = compose.services[name]
        vendor = vendors.get(name, default_vendor)
        argv = [executable(name, service.command[0], bin_dir), *service.command[1:],
                "--dds", vendor]
        for pair in overrides:
            argv += ["--set", pair]
        if args.log_level:
            argv += ["--log-level", args.log_level]
        env = {**run_env, **service.environment,
               "TANDEM_DOMAIN_ID": str(domain), "TANDEM_DDS": vendor}
        specs.append(ServiceSpec(name=name, argv=argv, env=env, vendor=vendor,
                                 restart=service.restart,
                                 log_path=os.path.join(out_dir, "logs", f"{name}.log")))
    return Plan(project=compose.project, domain=domain, compose_path=compose.path,
                out_dir=out_dir, plant=compose.plant(), services=specs)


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
