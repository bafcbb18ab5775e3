#!/usr/bin/python3
"""Benchmark: tandem-sim's speed on a scenario in each world (simulated seconds per wall second).

Runs tandem-sim several times, prints a table and writes JSON. A benchmark, not a test: it
asserts nothing about speed."""
import argparse
import json
import os
import platform
import sys
from pathlib import Path

import harness  # tools/bench: the bench's own tandem-sim runs


def main() -> int:
    here = Path(__file__).resolve()
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN_DIR", ""), help="directory of tandem-sim")
    ap.add_argument("--scenario", default=str(here.parents[2] / "scenarios" / "paper-mission.yaml"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--engine", action="append", choices=harness.ENGINES,
                    help="the world to fly (plant.engine; repeatable; default: each)")
    ap.add_argument("--out", default="sim_speed.json", help="JSON output file")
    args = ap.parse_args()
    sim = Path(args.bin) / "tandem-sim" if args.bin else Path("tandem-sim")
    if args.runs < 1:
        print("sim_speed: --runs must be >= 1", file=sys.stderr)
        return 2
    try:
        result = harness.sim_speeds(str(sim), args.scenario, args.runs, args.engine or list(harness.ENGINES))
    except harness.BenchError as error:
        print(f"sim_speed: {error}", file=sys.stderr)
        return 1
    result["runs"] = args.runs
    result["machine"] = {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                         "kernel": platform.release()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"{'scenario':<16} {'world':<34} {'runs':>4} {'median x real time':>19} {'min':>8} {'max':>8} {'wall s':>8}")
    for e in result["engines"].values():
        s = e["sim_speed_x_realtime"]
        print(f"{result['scenario']:<16} {e['world']:<34} {args.runs:>4} {s['median']:>19.0f} "
              f"{s['min']:>8.0f} {s['max']:>8.0f} {e['sim_wall_s_median']:>8.3f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
