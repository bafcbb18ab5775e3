#!/usr/bin/python3
"""Benchmark: the cost of DDS Security, per vendor: lockstep steps/s and realtime (1 kHz)
state -> rotor command latency (p50/p99), secure against not.

Runs `tandem run` (8 processes, loopback-only DDS) for each vendor with and without
--secure, alternating so that load on a shared machine falls on both alike; prints a table
and writes JSON. A benchmark, not a test: it asserts nothing about speed."""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

LOCKSTEP = """
name: bench-lockstep
duration_s: 9.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
"""
REALTIME = """
name: bench-realtime
duration_s: 10.0
takeoff: {altitude_m: 1.5, duration_s: 3.0}
forces:
  - {start_s: 4.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
"""


def fly(tandem: Path, scenario: Path, out: Path, vendor: str, mode: str, secure: Path | None) -> dict:
    cmd = [str(tandem), "run", "--scenario", str(scenario), "--out", str(out), "--mode", mode,
           "--dds", vendor, "--quiet"]
    if secure:
        cmd += ["--secure", str(secure)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {res.stderr.strip()}")
    return json.loads((out / "summary.json").read_text())


def pick(summary: dict, *path):
    value = summary
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN_DIR", "build/bin"), help="directory of tandem")
    ap.add_argument("--vendors", default="cyclonedds,fastdds")
    ap.add_argument("--runs", type=int, default=2, help="runs per configuration")
    ap.add_argument("--no-realtime", action="store_true")
    ap.add_argument("--out", default="security_cost.json", help="JSON output file")
    args = ap.parse_args()
    tandem = Path(args.bin) / "tandem"
    results = []
    with tempfile.TemporaryDirectory(prefix="tandem-bench-") as tmp:
        root = Path(tmp)
        ks = root / "ks"
        res = subprocess.run([str(tandem), "keystore", "create", str(ks)], capture_output=True, text=True)
        if res.returncode != 0:
            print(f"security_cost: {res.stderr.strip()}", file=sys.stderr)
            return 1
        (root / "lockstep.yaml").write_text(LOCKSTEP)
        (root / "realtime.yaml").write_text(REALTIME)
        modes = ["lockstep"] + ([] if args.no_realtime else ["realtime"])
        for vendor in args.vendors.split(","):
            for mode in modes:
                samples = {False: [], True: []}
                for run in range(args.runs):
                    for secure in (False, True):
                        out = root / f"{vendor}-{mode}-{int(secure)}-{run}"
                        summary = fly(tandem, root / f"{mode}.yaml", out, vendor, mode, ks if secure else None)
                        samples[secure].append(summary)
                for secure in (False, True):
                    s = samples[secure]
                    row = {"vendor": vendor, "mode": mode, "secure": secure, "runs": len(s)}
                    if mode == "lockstep":
                        steps = [pick(x, "timing", "steps_per_s") for x in s]
                        row["steps_per_s"] = statistics.median(v for v in steps if v is not None)
                    else:
                        p50 = [pick(x, "timing", "state_to_rotor_cmd_latency_us", "p50") for x in s]
                        p99 = [pick(x, "timing", "state_to_rotor_cmd_latency_us", "p99") for x in s]
                        row["latency_p50_us"] = statistics.median(v for v in p50 if v is not None)
                        row["latency_p99_us"] = statistics.median(v for v in p99 if v is not None)
                    results.append(row)
    load = os.getloadavg()
    report = {"results": results, "load_average_1_5_15": load,
              "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                          "kernel": platform.release()}}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"{'vendor':<11} {'mode':<9} {'secure':<7} {'steps/s':>8} {'p50 us':>8} {'p99 us':>8}")
    for r in results:
        steps = f"{r['steps_per_s']:.0f}" if "steps_per_s" in r else "-"
        p50 = f"{r['latency_p50_us']:.0f}" if "latency_p50_us" in r else "-"
        p99 = f"{r['latency_p99_us']:.0f}" if "latency_p99_us" in r else "-"
        print(f"{r['vendor']:<11} {r['mode']:<9} {str(r['secure']).lower():<7} {steps:>8} {p50:>8} {p99:>8}")
    print(f"(load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores: "
          f"wall-clock figures on a shared machine are noisy)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
