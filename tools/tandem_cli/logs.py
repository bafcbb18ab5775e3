"""tandem logs: print (and follow) the service logs of an `up` system or of a run's --out."""

import argparse
import os
import sys
import time

from . import options, state
from .command import Subcommand
from .errors import RunFailure, UsageError

FOLLOW_POLL_S = 0.2

DESCRIPTION = """\
Print the logs of the system started with 'tandem up' (same --compose and --domain), or of
a finished run with --out DIR. With several services each line is prefixed 'SERVICE | '.
-f keeps printing new lines until Ctrl-C (or until the supervisor is gone)."""


def configure(parser):
    options.add_compose_options(parser)
    parser.add_argument("service", nargs="?", help="only this service")
    parser.add_argument("-f", "--follow", action="store_true", help="follow new output")
    parser.add_argument("--tail", metavar="N", type=_count, help="only the last N lines")
    parser.add_argument("--out", metavar="DIR", help="logs of this run directory instead")


def _count(text):
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"{text!r} is not a non-negative integer")
    return int(text)


def run(args):
    logs, still_running = _sources(args)
    if args.service:
        if args.service not in logs:
            raise UsageError(f"unknown service {args.service!r}; services are: "
                             f"{', '.join(logs)}")
        logs = {args.service: logs[args.service]}
    prefix_width = max(len(name) for name in logs) if len(logs) > 1 else 0
    offsets = {}
    for name, path in logs.items():
        offsets[name] = _print_tail(name, path, args.tail, prefix_width)
    if args.follow:
        try:
            _follow(logs, offsets, prefix_width, still_running)
        except KeyboardInterrupt:
            pass
    return 0


def _sources(args):
    """({service: log path} in start order, a function telling whether to keep following)."""
    if args.out:
        log_dir = os.path.join(os.path.abspath(args.out), "logs")
        if not os.path.isdir(log_dir):
            raise UsageError(f"--out {args.out!r}: no logs directory in it")
        names = sorted(entry[:-4] for entry in os.listdir(log_dir) if entry.endswith(".log"))
        return {name: os.path.join(log_dir, f"{name}.log") for name in names}, lambda: True
    state_dir = state.locate(args)
    current = state.read(state_dir)
    if current is None:
        raise RunFailure(f"nothing is up (no state in {state_dir}); use --out DIR for the "
                         f"logs of a run")
    logs = {record["name"]: record["log"] for record in current["services"]}
    return logs, lambda: state.supervisor_alive(current)


def _print_tail(name, path, tail, prefix_width):
    """Print the file (or its last `tail` lines); return the offset reached."""
    try:
        with open(path, "rb") as handle:
            data = handle.read()
    except FileNotFoundError:
        return 0
    end = data.rfind(b"\n") + 1  # an unfinished last line is printed once it is complete
    lines = data[:end].decode("utf-8", errors="replace").splitlines()
    if tail is not None:
        lines = lines[-tail:] if tail else []
    _emit(name, lines, prefix_width)
    return end


def _follow(logs, offsets, prefix_width, still_running):
    while True:
        running = still_running()
        for name, path in logs.items():
            offsets[name] = _print_new(name, path, offsets[name], prefix_width)
        if not running:
            return
        time.sleep(FOLLOW_POLL_S)


def _print_new(name, path, offset, prefix_width):
    try:
        with open(path, "rb") as handle:
            if os.fstat(handle.fileno()).st_size < offset:
                offset = 0  # the file was truncated (a new start): read it from the top
            handle.seek(offset)
            data = handle.read()
    except FileNotFoundError:
        return offset
    end = data.rfind(b"\n") + 1
    _emit(name, data[:end].decode("utf-8", errors="replace").splitlines(), prefix_width)
    return offset + end


def _emit(name, lines, prefix_width):
    prefix = f"{name.ljust(prefix_width)} | " if prefix_width else ""
    for line in lines:
        sys.stdout.write(f"{prefix}{line}\n")
    sys.stdout.flush()


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
