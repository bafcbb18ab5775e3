#!/usr/bin/python3
"""Benchmark: tandem-sim's speed on a scenario (simulated seconds per wall second).

Runs tandem-sim several times, prints a table and writes JSON. A benchmark, not a test: it
asserts nothing about speed."""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def main() -> int:
    here = Path(__file__).resolve()
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN_DIR", ""), help="directory of tandem-sim")
    ap.add_argument("--scenario", default=str(here.parents[2] / "scenarios" / "paper-mission.yaml"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", default="sim_speed.json", help="JSON output file")
    args = ap.parse_args()
    sim = Path(args.bin) / "tandem-sim" if args.bin else Path("tandem-sim")
    if args.runs < 1:
        print("sim_speed: --runs must be >= 1", file=sys.stderr)
        return 2
    speeds, walls = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            res = subprocess.run([str(sim), "--scenario", args.scenario, "--out", tmp, "--quiet"],
                                 capture_output=True, text=True)
            if res.returncode != 0:
                print(f"sim_speed: tandem-sim failed: {res.stderr.strip()}", file=sys.stderr)
                return 1
            summary = json.loads((Path(tmp) / "summary.json").read_text())
            speeds.append(summary["sim_speed_x_realtime"])
            walls.append(summary["sim_wall_s"])
    result = {
        "scenario": Path(args.scenario).stem,
        "runs": args.runs,
        "sim_speed_x_realtime": {"median": statistics.median(speeds), "min": min(speeds), "max": max(speeds)},
        "sim_wall_s_median": statistics.median(walls),
        "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                    "kernel": platform.release()},
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"{'scenario':<16} {'runs':>4} {'median x real time':>19} {'min':>8} {'max':>8} {'wall s':>8}")
    print(f"{result['scenario']:<16} {args.runs:>4} {result['sim_speed_x_realtime']['median']:>19.0f} "
          f"{min(speeds):>8.0f} {max(speeds):>8.0f} {result['sim_wall_s_median']:>8.3f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
