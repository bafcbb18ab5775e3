"""Load a compose file: parse it, interpolate it, validate what the runner honours, order it.

Honoured locally: name, services.*.command, environment, depends_on, restart,
deploy.restart_policy and x-tandem. Everything else (image, networks, init, ...) is for the
container engines and is ignored here."""

import os
import re
import shlex
from dataclasses import dataclass, field

import yaml

from .errors import UsageError
from .interpolate import interpolate, interpolate_tree

RESTART_MODES = ("no", "on-failure", "always", "unless-stopped")
# deploy.restart_policy.condition -> the equivalent `restart:` mode.
_CONDITIONS = {"none": "no", "on-failure": "on-failure", "any": "always"}
_SERVICE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_DURATION_PART = re.compile(r"(\d+(?:\.\d+)?)(h|ms|us|m|s)")
_DURATION_UNITS = {"h": 3600.0, "m": 60.0, "s": 1.0, "ms": 1e-3, "us": 1e-6}


@dataclass(frozen=True)
class RestartPolicy:
    mode: str = "no"
    max_attempts: int | None = None  # None: unlimited
    delay_s: float | None = None  # None: the supervisor's back-off

    def allows(self, failed, restarts_so_far):
        """Whether a process that just exited (failed: non-zero code or signal) restarts."""
        if self.max_attempts is not None and restarts_so_far >= self.max_attempts:
            return False
        if self.mode == "on-failure":
            return failed
        return self.mode in ("always", "unless-stopped")

    def describe(self):
        limit = "" if self.max_attempts is None else f", max {self.max_attempts}"
        return f"{self.mode}{limit}"


@dataclass
class ServiceConfig:
    name: str
    command: list
    environment: dict
    depends_on: list
    restart: RestartPolicy
    tandem: dict = field(default_factory=dict)  # the x-tandem extension


@dataclass
class Compose:
    path: str
    project: str
    services: dict  # name -> ServiceConfig, in file order

    def start_order(self):
        return dependency_order({name: s.depends_on for name, s in self.services.items()})

    def plant(self):
        """The service whose clean exit ends a run: x-tandem.role 'plant', else 'plant'."""
        for name, service in self.services.items():
            if service.tandem.get("role") == "plant":
                return name
        if "plant" in self.services:
            return "plant"
        raise UsageError(f"{self.path}: no plant service: expected a service named 'plant' "
                         f"or one with 'x-tandem: {{role: plant}}'")


def read_yaml(path):
    try:
        with open(path, encoding="utf-8") as handle:
            document = yaml.safe_load(handle)
    except FileNotFoundError:
        raise UsageError(f"compose file {path!r} not found") from None
    except OSError as error:
        raise UsageError(f"compose file {path!r} cannot be read: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise UsageError(f"compose file {path!r} is not valid YAML: {error}") from None
    if not isinstance(document, dict):
        raise UsageError(f"compose file {path!r}: expected a mapping at the top level, "
                         f"got {type(document).__name__}")
    return document


def project_name(path, env):
    """The compose project name: `name:` (interpolated), else the file's directory name."""
    document = read_yaml(path)
    name = document.get("name")
    if name is None:
        name = os.path.basename(os.path.dirname(os.path.abspath(path)))
        name = re.sub(r"[^a-z0-9_-]", "", name.lower()) or "default"
    return interpolate(str(name), env, f"{path}: name")


def load_compose(path, env):
    """Parse, interpolate (from the mapping env) and validate the compose file at path."""
    document = read_yaml(path)
    services = document.get("services")
    if not isinstance(services, dict) or not services:
        raise UsageError(f"compose file {path!r}: expected a non-empty 'services' mapping")
    services = interpolate_tree(services, env, f"{path}: services")
    configs = {}
    for name, raw in services.items():
        where = f"{path}: service '{name}'"
        if not isinstance(name, str) or not _SERVICE_NAME.match(name):
            raise UsageError(f"{path}: service name {name!r}: expected letters, digits, "
                             f"'.', '_' or '-', starting with a letter or digit")
        if not isinstance(raw, dict):
            raise UsageError(f"{where}: expected a mapping, got {type(raw).__name__}")
        configs[name] = ServiceConfig(
            name=name,
            command=_command(raw.get("command"), where),
            environment=_environment(raw.get("environment"), env, where),
            depends_on=_depends_on(raw.get("depends_on"), where),
            restart=_restart_policy(raw, where),
            tandem=_mapping(raw.get("x-tandem"), f"{where}: x-tandem"))
    for service in configs.values():
        for dependency in service.depends_on:
            if dependency not in configs:
                raise UsageError(f"{path}: service '{service.name}' depends on unknown service "
                                 f"'{dependency}'; services are: {', '.join(configs)}")
    compose = Compose(path=path, project=project_name(path, env), services=configs)
    compose.start_order()  # reject cycles now, not at start time
    return compose


def _mapping(value, where):
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise UsageError(f"{where}: expected a mapping, got {value!r}")
    return value


def _command(value, where):
    if isinstance(value, str):
        value = shlex.split(value)
    if not isinstance(value, list) or not value:
        raise UsageError(f"{where}: 'command' must be a non-empty list (or string), got {value!r}")
    for item in value:
        if isinstance(item, (dict, list)) or item is None:
            raise UsageError(f"{where}: 'command' items must be strings, got {item!r}")
    return [str(item) for item in value]


def _environment(value, env, where):
    """compose `environment:` as a dict; a name without a value is taken from env if set."""
    if value is None:
        return {}
    if isinstance(value, list):
        pairs = [item.split("=", 1) if "=" in item else (item, None) for item in map(str, value)]
    elif isinstance(value, dict):
        pairs = list(value.items())
    else:
        raise UsageError(f"{where}: 'environment' must be a mapping or a list, got {value!r}")
    result = {}
    for key, item in pairs:
        if item is None:
            if key in env:
                result[key] = env[key]
        elif isinstance(item, bool):
            raise UsageError(f"{where}: environment {key}: quote the boolean {item!r} "
                             f"(compose requires a string)")
        else:
            result[str(key)] = str(item)
    return result


def _depends_on(value, where):
    if value is None:
        return []
    if isinstance(value, dict):  # long form: {name: {condition: ...}}; every condition = started
        return list(value)
    if isinstance(value, list) and all(isinstance(item, str) for item in value):
        return list(value)
    raise UsageError(f"{where}: 'depends_on' must be a list of service names or a mapping, "
                     f"got {value!r}")


def _restart_policy(raw, where):
    """`deploy.restart_policy` wins over `restart:` (as in the compose specification)."""
    restart = raw.get("restart", "no")
    if restart is False:  # an unquoted `no` in YAML 1.1
        restart = "no"
    mode, _, limit = str(restart).partition(":")
    if mode not in RESTART_MODES or (limit and mode != "on-failure"):
        raise UsageError(f"{where}: restart {restart!r}: expected one of "
                         f"{', '.join(RESTART_MODES)} (or on-failure:N)")
    max_attempts = _non_negative_int(limit, f"{where}: restart on-failure:N") if limit else None
    delay_s = None
    deploy = _mapping(raw.get("deploy"), f"{where}: deploy")
    policy = _mapping(deploy.get("restart_policy"), f"{where}: deploy.restart_policy")
    if "condition" in policy:
        condition = policy["condition"]
        if condition not in _CONDITIONS:
            raise UsageError(f"{where}: deploy.restart_policy.condition {condition!r}: expected "
                             f"one of {', '.join(_CONDITIONS)}")
        mode = _CONDITIONS[condition]
    if "max_attempts" in policy:
        max_attempts = _non_negative_int(policy["max_attempts"],
                                         f"{where}: deploy.restart_policy.max_attempts")
    if "delay" in policy:
        delay_s = parse_duration(policy["delay"], f"{where}: deploy.restart_policy.delay")
    return RestartPolicy(mode=mode, max_attempts=max_attempts, delay_s=delay_s)


def _non_negative_int(value, where):
    try:
        number = int(str(value))
    except ValueError:
        number = -1
    if number < 0:
        raise UsageError(f"{where}: {value!r} is not a non-negative integer")
    return number


def parse_duration(value, where):
    """A compose duration ('1m30s', '500ms', '2s'); a bare number means seconds."""
    text = str(value).strip()
    try:
        return max(0.0, float(text))
    except ValueError:
        pass
    parts = _DURATION_PART.findall(text)
    if not parts or "".join(number + unit for number, unit in parts) != text:
        raise UsageError(f"{where}: {value!r} is not a duration such as '500ms', '2s', '1m30s'")
    return sum(float(number) * _DURATION_UNITS[unit] for number, unit in parts)


def dependency_order(dependencies):
    """Names ordered so that each comes after everything it depends on; ties keep file order.

    dependencies: name -> list of names. A cycle is a UsageError naming it."""
    order, done, path = [], set(), []

    def visit(name):
        if name in done:
            return
        if name in path:
            cycle = path[path.index(name):] + [name]
            raise UsageError(f"depends_on cycle: {' -> '.join(cycle)}")
        path.append(name)
        for dependency in dependencies.get(name, []):
            visit(dependency)
        path.pop()
        done.add(name)
        order.append(name)

    for name in dependencies:
        visit(name)
    return order


@dataclass(frozen=True)
class TopicGrant:
    publishes: list
    subscribes: list


_TOPIC_NAME = re.compile(r"^[A-Za-z_/][A-Za-z0-9_/]*$")


def _topic_list(value, where):
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(item, str) for item in value):
        raise UsageError(f"{where}: expected a list of topic names, got {value!r}")
    for topic in value:
        if not _TOPIC_NAME.match(topic):
            raise UsageError(f"{where}: topic {topic!r}: expected letters, digits, '_' and '/' "
                             f"(e.g. tandem/human_wrench)")
    return value


def load_topic_grants(path):
    """{service: TopicGrant}: the topics each service publishes and subscribes to, from its
    x-tandem block plus the top-level x-tandem.every-service block. The keystore grants
    exactly these (docs/security.md); the values are literal, nothing is interpolated."""
    document = read_yaml(path)
    services = document.get("services")
    if not isinstance(services, dict) or not services:
        raise UsageError(f"compose file {path!r}: expected a non-empty 'services' mapping")
    top = _mapping(document.get("x-tandem"), f"{path}: x-tandem")
    every = _mapping(top.get("every-service"), f"{path}: x-tandem.every-service")
    common_pub = _topic_list(every.get("publishes"), f"{path}: x-tandem.every-service.publishes")
    common_sub = _topic_list(every.get("subscribes"), f"{path}: x-tandem.every-service.subscribes")
    grants = {}
    for name, raw in services.items():
        where = f"{path}: service '{name}': x-tandem"
        block = _mapping(raw.get("x-tandem") if isinstance(raw, dict) else None, where)
        if "publishes" not in block and "subscribes" not in block:
            raise UsageError(f"{where}: no 'publishes'/'subscribes': expected the topics the "
                             f"service uses (its DDS Security permissions grant exactly those)")
        publishes = _topic_list(block.get("publishes"), f"{where}.publishes")
        subscribes = _topic_list(block.get("subscribes"), f"{where}.subscribes")
        grants[name] = TopicGrant(
            publishes=sorted(set(publishes) | set(common_pub)),
            subscribes=sorted(set(subscribes) | set(common_sub)))
    return grants
