"""tandem bench: the benchmark harness (tools/bench/harness.py) as a tandem command."""

import json
import os
import sys

from . import options, paths
from .command import Subcommand
from .errors import UsageError

DESCRIPTION = """\
Measure, side by side in one run: a ping-pong on each DDS vendor's own API, through Tandem's
bus and with Cyclone's ddsperf (the bus overhead); the 8-process lockstep loop on Fast,
Cyclone and mixed vendors (steps/s, chain time against hops x raw latency, per-hop
breakdown); the 1 kHz realtime loop (state -> rotor command latency, deadline misses, CPU %
and RSS per process); N = 2, 4, 8 quadrotors; the allocation's compute time; tandem-sim's
speed; the hot path before and after its optimisation. Writes DIR/bench.json, DIR/bench.md
and DIR/figures/, prints the tables. A benchmark: nothing is asserted about speed. Every DDS
process runs loopback-only. --quick takes about 2 minutes, the full run about 15. Exit codes:
0 every measurement done, 1 some measurement failed (named in bench.json "failures"),
2 usage error."""


def configure(parser):
    parser.add_argument("--out", metavar="DIR", required=True, help="output directory")
    parser.add_argument("--quick", action="store_true",
                        help="short durations (about 2 minutes in all; CI runs this)")
    parser.add_argument("--domain", metavar="N",
                        help="DDS domain id of every process (default: $TANDEM_DOMAIN_ID, else 0)")
    parser.add_argument("--only", metavar="SECTION", action="append", default=[],
                        help="run only this section (repeatable): baseline, lockstep, realtime, "
                             "scaling, allocation, world, sim, optimisation, scheduling, recording")
    parser.add_argument("--no-plots", action="store_true", help="do not write DIR/figures/*.png")


def run(args):
    sys.path.insert(0, os.path.join(paths.TOOLS_DIR, "bench"))
    import harness  # noqa: E402  (tools/bench, on the path only for this command)
    import report  # noqa: E402

    measured = [s for s in harness.SECTIONS if s != "machine"]
    for name in args.only:
        if name not in measured:
            raise UsageError(f"--only {name!r}: expected one of {', '.join(measured)}")
    sections = set(args.only or measured)
    domain = options.domain_id(args.domain)
    out = os.path.abspath(args.out)
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as error:
        raise UsageError(f"--out {args.out!r}: cannot create it: {error.strerror}") from None
    bench = harness.Bench(paths.bin_dir(args.invoked_as), out, args.quick, domain, sections)
    progress = harness.Progress(bench.steps())
    bench.progress = progress
    try:
        result = bench.run()
    finally:
        progress.close()
    figures = [] if args.no_plots else report.plots(result, os.path.join(out, "figures"))
    result["figures"] = [os.path.relpath(f, out) for f in figures]
    with open(os.path.join(out, "bench.json"), "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    text = report.markdown(result)
    with open(os.path.join(out, "bench.md"), "w") as f:
        f.write(text + "\n")
    print(text)
    print(f"tandem bench: wrote {os.path.join(out, 'bench.json')} and bench.md")
    if result["failures"]:
        print(f"tandem bench: {len(result['failures'])} measurement(s) failed: "
              + "; ".join(result["failures"]), file=sys.stderr)
        return 1
    return 0


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
