"""tandem sweep: fly one scenario in process (tandem-sim) for each value of one parameter and
find where the controllers stop holding the baseline's errors (docs/worlds.md, "Beyond the
paper").

Every value is flown with `--set KEY=VALUE` on top of the common `--set`s; so is the
baseline (`--baseline VALUE`). A value *holds* when its flight neither crashed nor diverged
and its metric (default max_position_error_m) is within FACTOR (default 2) times the
baseline's. The values are taken in the order given, from the baseline outwards; the
threshold lies between the last value that holds and the first that does not, and `--refine N`
bisects that interval N more times (geometrically where both ends are positive and an order of
magnitude apart; vectors componentwise). Writes DIR/sweep.json (every flight: value, x, figures,
holds; the threshold) and DIR/sweep.md; `tools/plot --sweep DIR/sweep.json` draws it."""

import json
import math
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor

import yaml

from . import options, paths
from .command import Subcommand
from .errors import RunFailure, UsageError
from .report import write_json

FIGURES = ("max_position_error_m", "max_tilt_deg", "touchdown_speed_mps", "crashed", "diverged")


def configure(parser):
    parser.add_argument("--scenario", metavar="FILE", required=True, help="scenario file")
    parser.add_argument("--out", metavar="DIR", required=True, help="output directory: sweep.json, sweep.md, "
                        "runs/ (one tandem-sim directory per flight)")
    parser.add_argument("--key", metavar="KEY", required=True,
                        help="the parameter swept, dotted (e.g. plant.dart.beam_stiffness_nm_per_rad)")
    parser.add_argument("--value", metavar="V", action="append", default=[], dest="values",
                        help="a value of KEY, as YAML (repeatable, from the baseline outwards): 1000, [0, 0.1, 0]")
    parser.add_argument("--baseline", metavar="V", required=True, help="the value whose errors are the reference")
    parser.add_argument("--metric", metavar="NAME", default="max_position_error_m",
                        help="the summary.json figure compared (default max_position_error_m)")
    parser.add_argument("--factor", metavar="F", type=float, default=2.0,
                        help="a value holds within F times the baseline's metric (default 2)")
    parser.add_argument("--refine", metavar="N", type=int, default=0,
                        help="bisect the threshold's interval N more times (default 0)")
    parser.add_argument("--jobs", metavar="J", type=int, default=2, help="flights at once (default 2)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                        help="parameter override for every flight (repeatable), e.g. plant.engine=dart")
    parser.add_argument("--params", metavar="FILE", help="parameter file for every flight")


def _value(text, what):
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UsageError(f"{what} {text!r}: not YAML ({exc.problem}): expected a number, a word or a list") from None
    if isinstance(value, list) and not all(isinstance(v, (int, float)) for v in value):
        raise UsageError(f"{what} {text!r}: expected a list of numbers")
    return value


def x_of(value):
    """The number a value is plotted at: itself, or a vector's length; None for a word."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, list):
        return math.sqrt(sum(float(v) * float(v) for v in value))
    return None


def between(a, b):
    """The value halfway from a to b: geometric for positive scalars an order of magnitude
    apart, else arithmetic; vectors componentwise; None if they cannot be bisected."""
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if a > 0 and b > 0 and max(a, b) / min(a, b) >= 10:
            return math.sqrt(a * b)
        return (a + b) / 2.0
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [(float(u) + float(v)) / 2.0 for u, v in zip(a, b)]
    return None


def text_of(value):
    return json.dumps(value)


def holds(figures, reference, metric, factor):
    """A flight holds: no crash, no divergence, the metric finite and within factor x reference."""
    if figures.get("crashed") or figures.get("diverged"):
        return False
    got = figures.get(metric)
    if not isinstance(got, (int, float)) or not math.isfinite(got):
        return False
    return got <= factor * reference


def threshold(points):
    """(last holding, first failing) in the order flown from the baseline outwards, or None."""
    last = None
    for point in points:
        if not point["holds"]:
            return last, point
        last = point
    return None


class Flights:
    def __init__(self, args, scenario, params, overrides):
        self.args = args
        self.scenario = scenario
        self.params = params
        self.overrides = overrides
        self.sim = os.path.join(paths.bin_dir(args.invoked_as), "tandem-sim")
        self.out = os.path.abspath(args.out)

    def fly(self, index, value):
        """Flight `index` (0: the baseline) with KEY = value, in DIR/runs/<index>."""
        run_dir = os.path.join(self.out, "runs", f"{index:03d}")
        cmd = [self.sim, "--scenario", self.scenario, "--out", run_dir, "--quiet"]
        if self.params:
            cmd += ["--params", self.params]
        for item in self.overrides:
            cmd += ["--set", item]
        cmd += ["--set", f"{self.args.key}={text_of(value)}"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        summary_path = os.path.join(run_dir, "summary.json")
        if res.returncode == 2 or not os.path.exists(summary_path):
            raise RunFailure(f"tandem-sim with {self.args.key}={text_of(value)} failed (exit code "
                             f"{res.returncode}): {res.stderr.strip()}")
        with open(summary_path, encoding="utf-8") as handle:
            summary = json.load(handle)
        figures = {name: summary.get(name) for name in FIGURES}
        return {"value": value, "x": x_of(value), "run": run_dir, "world": summary.get("world"),
                "exit_code": res.returncode, **figures}


def run(args):
    scenario = options.existing_file(args.scenario, "--scenario")
    params = options.existing_file(args.params, "--params") if args.params else None
    overrides = options.overrides(args.overrides)
    if not args.values:
        raise UsageError("--value: expected at least one value to sweep")
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: expected at least 1")
    if args.refine < 0:
        raise UsageError(f"--refine {args.refine}: expected 0 or more")
    if not args.factor > 1.0:
        raise UsageError(f"--factor {args.factor}: expected a number above 1")
    if args.metric not in FIGURES[:3]:
        raise UsageError(f"--metric {args.metric!r}: expected one of {', '.join(FIGURES[:3])}")
    baseline_value = _value(args.baseline, "--baseline")
    values = [_value(v, "--value") for v in args.values]
    flights = Flights(args, scenario, params, overrides)

    baseline = flights.fly(0, baseline_value)
    reference = baseline.get(args.metric)
    if baseline["crashed"] or baseline["diverged"] or not isinstance(reference, (int, float)) or not reference > 0:
        raise RunFailure(f"the baseline {args.key}={text_of(baseline_value)} gives no reference: crashed "
                         f"{baseline['crashed']}, diverged {baseline['diverged']}, {args.metric} {reference}")
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        points = list(pool.map(flights.fly, range(1, len(values) + 1), values))
    for point in points:
        point["holds"] = holds(point, reference, args.metric, args.factor)

    found = threshold(points)
    refined = []
    if found and found[0] is not None:
        last, first = found
        for step in range(args.refine):
            middle = between(last["value"], first["value"])
            if middle is None:
                break
            point = flights.fly(len(values) + 1 + step, middle)
            point["holds"] = holds(point, reference, args.metric, args.factor)
            refined.append(point)
            if point["holds"]:
                last = point
            else:
                first = point
        found = (last, first)

    result = {"scenario": scenario, "key": args.key, "metric": args.metric, "factor": args.factor,
              "overrides": overrides, "baseline": baseline, "reference": reference,
              "limit": args.factor * reference, "points": points, "refined": refined,
              "threshold": None if not found else {
                  "last_holding": None if found[0] is None else found[0]["value"],
                  "first_failing": found[1]["value"],
                  "last_holding_x": None if found[0] is None else found[0]["x"],
                  "first_failing_x": found[1]["x"]}}
    os.makedirs(flights.out, exist_ok=True)
    write_json(os.path.join(flights.out, "sweep.json"), result)
    with open(os.path.join(flights.out, "sweep.md"), "w", encoding="utf-8") as handle:
        handle.write(markdown(result))
    print(markdown(result), end="")
    return 0


def _number(value, digits=4):
    return "-" if not isinstance(value, (int, float)) or isinstance(value, bool) else f"{value:.{digits}g}"


def markdown(result):
    lines = [f"# Sweep of {result['key']}", "",
             f"Scenario `{os.path.basename(result['scenario'])}`; baseline {text_of(result['baseline']['value'])}: "
             f"{result['metric']} {_number(result['reference'])}; a value holds within {result['factor']:g} x that "
             f"({_number(result['limit'])}) without a crash.", "",
             f"| {result['key']} | {result['metric']} | max tilt (deg) | touchdown (m/s) | crashed | holds |",
             "|---|---|---|---|---|---|"]
    for point in [result["baseline"], *result["points"], *result["refined"]]:
        mark = "baseline" if point is result["baseline"] else ("yes" if point["holds"] else "**no**")
        lines.append(f"| {text_of(point['value'])} | {_number(point.get(result['metric']))} | "
                     f"{_number(point.get('max_tilt_deg'))} | {_number(point.get('touchdown_speed_mps'))} | "
                     f"{point.get('crashed')} | {mark} |")
    found = result["threshold"]
    lines.append("")
    if found is None:
        lines.append("Every value held.")
    elif found["last_holding"] is None:
        lines.append(f"The first value, {text_of(found['first_failing'])}, does not hold.")
    else:
        lines.append(f"Threshold: between {text_of(found['last_holding'])} (holds) and "
                     f"{text_of(found['first_failing'])} (does not).")
    return "\n".join(lines) + "\n"


COMMAND = Subcommand(configure=configure, run=run, description=__doc__)
