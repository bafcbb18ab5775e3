"""`tandem COMMAND ...`: dispatch to the subcommand modules.

Adding a subcommand is one line in COMMANDS: its name, module and summary; the module holds
a Subcommand (configure(parser), run(args) -> exit code) named COMMAND unless the entry names
another. A module is imported only when its command runs. Names starting with '_' are
internal and not listed."""

import argparse
import importlib
import sys
from dataclasses import dataclass

from .errors import USAGE_EXIT, TandemError


@dataclass(frozen=True)
class Entry:
    module: str
    summary: str
    attribute: str = "COMMAND"  # the Subcommand object in the module


COMMANDS = {
    "run": Entry("tandem_cli.run", "run a scenario to completion and collect its output"),
    "up": Entry("tandem_cli.updown", "start the system in the background (compose style)", "UP"),
    "down": Entry("tandem_cli.updown", "stop a system started with 'up', remove its state",
                  "DOWN"),
    "ps": Entry("tandem_cli.ps", "list the services of a system started with 'up'"),
    "logs": Entry("tandem_cli.logs", "print the logs of a system started with 'up' or of a run"),
    "chaos": Entry("tandem_cli.chaos", "inject faults into a system started with 'up'"),
    "deploy": Entry("tandem_cli.deploy", "build the container images of deploy/compose.yaml"),
    "campaign": Entry("tandem_cli.campaign", "fly a scenario under a grid of faults and judge "
                      "every flight: safe or not"),
    "sweep": Entry("tandem_cli.sweep", "fly a scenario for each value of one parameter and find where "
                   "the controllers stop holding the baseline's errors"),
    "bench": Entry("tandem_cli.bench", "measure the middleware, the distributed loop and the simulator"),
    "keystore": Entry("tandem_cli.keystore", "create a DDS Security keystore, issue or rotate "
                      "a service's identity and permissions"),
    "monitor": Entry("tandem_cli.monitor", "watch a running system over DDS: list, hz, echo, latency, "
                     "health, foxglove"),
    "push": Entry("tandem_cli.monitor", "push the beam yourself from this terminal (a realtime run)", "PUSH"),
    "record": Entry("tandem_cli.record", "read a recording: its topics and counts, or CSV"),
    "_supervise": Entry("tandem_cli.updown", "the detached supervisor of 'up'", "SUPERVISE"),
}


def usage():
    width = max(len(name) for name in COMMANDS)
    lines = [f"  {name.ljust(width)}  {entry.summary}" for name, entry in COMMANDS.items()
             if not name.startswith("_")]
    return ("usage: tandem COMMAND [OPTIONS]\n\n"
            "Run Tandem's services as local processes from deploy/compose.yaml.\n\n"
            "commands:\n" + "\n".join(lines) +
            "\n\nRun 'tandem COMMAND --help' for the options of a command.\n")


def load(name):
    entry = COMMANDS[name]
    return getattr(importlib.import_module(entry.module), entry.attribute)


def main(argv, invoked_as):
    if not argv:
        sys.stderr.write(usage())
        return USAGE_EXIT
    if argv[0] in ("-h", "--help", "help"):
        sys.stdout.write(usage())
        return 0
    name = argv[0]
    if name not in COMMANDS:
        public = ", ".join(n for n in COMMANDS if not n.startswith("_"))
        print(f"tandem: unknown command {name!r}; commands are: {public} "
              f"(see 'tandem --help')", file=sys.stderr)
        return USAGE_EXIT
    command = load(name)
    if getattr(command, "passthrough", False):
        # A command that parses its own arguments (a program of its own, e.g. tandem-monitor).
        try:
            return command.run(argv[1:], invoked_as)
        except TandemError as error:
            print(f"tandem {name}: {error}", file=sys.stderr)
            return error.exit_code
    parser = argparse.ArgumentParser(prog=f"tandem {name}", description=command.description
                                     or COMMANDS[name].summary,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    command.configure(parser)
    args = parser.parse_args(argv[1:])  # exits 2 with a usage message on bad options
    args.invoked_as = invoked_as
    try:
        return command.run(args)
    except TandemError as error:
        print(f"tandem {name}: {error}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        print(f"tandem {name}: interrupted", file=sys.stderr)
        return 130
