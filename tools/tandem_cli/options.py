"""Command-line options shared by several commands, and their validation."""

import argparse
import os

from .errors import UsageError

# `--record` without a file: this name in the run's --out directory (RECORD_IN_OUT_DIR marks
# that no file was given, so that an explicit `--record recording.mcap` stays where it says).
DEFAULT_RECORDING = "recording.mcap"
RECORD_IN_OUT_DIR = "\0" + DEFAULT_RECORDING
RECORDING_EXTENSIONS = (".mcap", ".db3")

VENDORS = ("fastdds", "cyclonedds")
# Cyclone DDS by default: on the reference machine its lockstep loop runs about 2.8x faster
# (docs/benchmarks.md) and it rejects a bad configuration loudly.
DEFAULT_VENDOR = "cyclonedds"
MODES = ("lockstep", "realtime")
LOG_LEVELS = ("trace", "debug", "info", "warn", "error", "critical", "off")
MAX_DOMAIN_ID = 232  # the largest domain id the RTPS port mapping allows on UDP


def add_compose_options(parser):
    """Options that locate a system: the compose file (project name) and the DDS domain."""
    parser.add_argument("--compose", metavar="FILE",
                        help="compose file (default: <repo>/deploy/compose.yaml)")
    parser.add_argument("--domain", metavar="N",
                        help="DDS domain id (default: $TANDEM_DOMAIN_ID, else 0)")


def add_system_options(parser, out_required):
    """Options that configure the services of a run (tandem run, tandem up)."""
    add_compose_options(parser)
    parser.add_argument("--scenario", metavar="FILE",
                        help="scenario file (default: $TANDEM_SCENARIO)")
    parser.add_argument("--out", metavar="DIR", required=out_required,
                        help="output directory: logs/, processes.json, the plant's results"
                        + ("" if out_required else " (default: a new directory under "
                           "/tmp/tandem-$UID/runs)"))
    parser.add_argument("--dds", metavar="VENDOR",
                        help=f"DDS vendor of every service: {' or '.join(VENDORS)} "
                             f"(default: $TANDEM_DDS, else cyclonedds)")
    parser.add_argument("--dds-of", metavar="SERVICE=VENDOR", action="append", default=[],
                        help="DDS vendor of one service (repeatable; overrides --dds)")
    parser.add_argument("--transport", choices=("udp", "shm"),
                        help="udp, or shm: Fast DDS's same-host shared memory as well (Cyclone DDS "
                             "processes stay on UDP loopback) (default: $TANDEM_TRANSPORT, else udp)")
    parser.add_argument("--mode", metavar="MODE",
                        help=f"{' or '.join(MODES)} (default: $TANDEM_MODE, else lockstep)")
    parser.add_argument("--params", metavar="FILE",
                        help="parameter file (default: $TANDEM_PARAMS, else "
                             "<repo>/config/default.yaml)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        dest="overrides", help="parameter override passed to every service "
                                               "(repeatable)")
    parser.add_argument("--log-level", metavar="LEVEL", choices=LOG_LEVELS,
                        help=f"log level passed to every service: {', '.join(LOG_LEVELS)}")
    parser.add_argument("--secure", metavar="DIR",
                        help="DDS Security with the keystore DIR ('tandem keystore create'): "
                             "each service runs as its own identity with only the topics its "
                             "x-tandem block lists; single-vendor only (docs/security.md)")
    parser.add_argument("--record", metavar="FILE", nargs="?", const=RECORD_IN_OUT_DIR,
                        help="also start the recorder, writing every topic to FILE: MCAP for "
                             ".mcap (the default, DIR/recording.mcap when FILE is left out), "
                             "rosbag2's SQLite layout for .db3 (docs/recording.md); the run "
                             "starts once it is matched")


def add_fault_option(parser):
    """--fault SPEC for `tandem run` (the grammar is in fault.py and docs/runner.md)."""
    parser.add_argument("--fault", metavar="SPEC", action="append", default=[], dest="faults",
                        help="inject a fault (repeatable): kill:SERVICE@T, stop:SERVICE@T+D, "
                             "restart:SERVICE@T (fired by the runner at sim time T; D is wall "
                             "time), delay:TOPIC@T=MS, drop:TOPIC@T+D=P, corrupt:TOPIC@T+D "
                             "(passed to the services in TANDEM_FAULTS)")


def domain_id(value):
    """--domain, else $TANDEM_DOMAIN_ID, else 0; an integer in 0..232."""
    source = "--domain"
    if value is None:
        value, source = os.environ.get("TANDEM_DOMAIN_ID"), "TANDEM_DOMAIN_ID"
    if value is None or value == "":
        return 0
    try:
        number = int(value)
    except ValueError:
        number = -1
    if not 0 <= number <= MAX_DOMAIN_ID:
        raise UsageError(f"{source} {value!r}: expected an integer from 0 to {MAX_DOMAIN_ID}")
    return number


def vendor(value, source):
    if value not in VENDORS:
        raise UsageError(f"{source}: unknown DDS vendor {value!r}; expected "
                         f"{' or '.join(VENDORS)}")
    return value


def default_vendor(option):
    """--dds, else $TANDEM_DDS, else the default vendor."""
    if option is not None:
        return vendor(option, "--dds")
    from_env = os.environ.get("TANDEM_DDS")
    if from_env:
        return vendor(from_env, "TANDEM_DDS")
    return DEFAULT_VENDOR


def vendors_of(pairs, services):
    """--dds-of SERVICE=VENDOR pairs as {service: vendor}, checked against the services."""
    chosen = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise UsageError(f"--dds-of {pair!r}: expected SERVICE=VENDOR")
        if name not in services:
            raise UsageError(f"--dds-of {pair!r}: unknown service {name!r}; services are: "
                             f"{', '.join(services)}")
        chosen[name] = vendor(value, f"--dds-of {pair!r}")
    return chosen


def mode(value):
    source = "--mode"
    if value is None:
        value, source = os.environ.get("TANDEM_MODE") or MODES[0], "TANDEM_MODE"
    if value not in MODES:
        raise UsageError(f"{source} {value!r}: expected {' or '.join(MODES)}")
    return value


def overrides(pairs):
    for pair in pairs:
        key, sep, _ = pair.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set {pair!r}: expected KEY=VALUE")
    return list(pairs)


def existing_file(value, source):
    """The absolute path of an existing regular file, else a UsageError naming source."""
    if not value:
        raise UsageError(f"{source} is required")
    path = os.path.abspath(value)
    if not os.path.isfile(path):
        raise UsageError(f"{source} {value!r}: no such file")
    return path


def positive_seconds(text):
    """argparse type for --timeout-s: a number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number of seconds")
    return value
