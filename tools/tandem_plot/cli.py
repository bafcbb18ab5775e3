"""Command line of tools/plot."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import derived as d
from .data import PlotInputError, load_run
from .events import TimeDecor, events_from_summary
from .figures import FIGURES, Context, figure_names

DESCRIPTION = """\
Plot a Tandem run: reads DIR/trajectory.csv (and DIR/summary.json when present) written by
tandem-sim or by the distributed system, or a recording (--recording FILE, made with
`tandem run --record FILE`), and writes PNG figures:

  fig5_states.png  orientation / position / linear velocity, desired (dashed) vs actual,
                   bottom row: normalised tracking errors e(t) / max_t e (paper Fig. 5)
  fig6_inputs.png  U_th (N) and U_m1..U_m3 (N m) (paper Fig. 6)
  fig4c_path.png   3D path, actual and reference, start/end markers (paper Fig. 4c)
  rotors.png       every rotor speed w_<uav>_<rotor>_radps with limits if known,
                   human force, adaptive gains kv1..kv3
  sweep.png        (--sweep FILE) a parameter sweep of `tandem sweep`: the metric against
                   the swept value, the baseline and its limit, the threshold
  latency.png      (recordings only) histogram of the latency of every hop of the
                   chain, of the whole chain and of publication to the recorder

Intervals with a non-zero human force are shaded on the time axes; failsafe transitions
(summary.json failsafe_events, or a recording's tandem/status samples) and faults
(summary.json faults; for a recording the summary.json beside it) are drawn as vertical
lines. See docs/plotting.md."""

EPILOG = "exit status: 0 figures written, 2 input or usage error"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tools/plot", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="DIR", nargs="?",
                   help="run directory containing trajectory.csv (or a recording file)")
    p.add_argument("--recording", metavar="FILE",
                   help="plot a recording of tandem-recorder instead of a run directory")
    p.add_argument("--sweep", metavar="FILE",
                   help="plot the sweep.json of `tandem sweep` (sweep.png) instead of a run")
    p.add_argument("--out", metavar="OUTDIR", help="output directory (default DIR/figures)")
    p.add_argument("--title", metavar="T", help="figure title (default: summary.json 'scenario', "
                   "else the run directory name)")
    p.add_argument("--only", metavar="NAME", action="append", choices=figure_names(),
                   help="write only this figure (repeatable): " + ", ".join(figure_names()))
    p.add_argument("--force-threshold", metavar="N", type=float, default=d.DEFAULT_FORCE_THRESHOLD_N,
                   help="human force norm (N) above which an instant is shaded as 'force applied' "
                   f"(default {d.DEFAULT_FORCE_THRESHOLD_N:g})")
    p.add_argument("--rotor-limits", metavar=("MIN", "MAX"), nargs=2, type=float,
                   help="rotor speed limits in rad/s (default: from summary.json when it has them)")
    p.add_argument("--dpi", type=int, default=120, help="resolution of the PNGs (default 120)")
    return p


def _title(run, given: str | None) -> str:
    if given:
        return given
    scenario = run.summary.get("scenario")
    if isinstance(scenario, str) and scenario:
        return scenario
    if isinstance(scenario, dict) and isinstance(scenario.get("name"), str):
        return scenario["name"]
    return run.name


def run_cli(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.dpi < 30 or args.dpi > 600:
        parser.error("--dpi must be between 30 and 600")
    if args.force_threshold < 0:
        parser.error("--force-threshold must not be negative")
    if args.rotor_limits and not args.rotor_limits[1] > args.rotor_limits[0]:
        parser.error("--rotor-limits: MAX must be greater than MIN")

    if args.sweep is not None:
        if args.run is not None or args.recording is not None:
            parser.error("--sweep FILE is plotted on its own (no DIR, no --recording)")
        return _plot_sweep(args)
    if (args.run is None) == (args.recording is None):
        parser.error("give a run directory DIR or --recording FILE (one of them)")
    run = load_run(args.recording or args.run)
    if args.recording and run.recording is None:
        raise PlotInputError(f"--recording {args.recording}: not a recording (expected the "
                             f"SQLite file tandem-recorder writes)")
    # Figures that need a recording are left out for a run directory unless asked for.
    selected = [f for f in FIGURES if (f.name in args.only if args.only else
                                      (run.recording is not None or not f.recording_only))]

    problems = []
    for spec in selected:
        if spec.recording_only and run.recording is None:
            raise PlotInputError(f"{run.source}: figure '{spec.name}' needs a recording "
                                 f"(--recording FILE); a trajectory.csv has no per-sample stamps")
        missing = [c for c in spec.required if not run.has(c)]
        if missing:
            problems.append(f"  {spec.name}: " + ", ".join(f"'{c}'" for c in missing))
    if problems:
        raise PlotInputError(f"{run.source}: missing column(s) needed by the figures:\n"
                             + "\n".join(problems)
                             + "\n(use --only NAME to write only the figures the file supports)")

    events, warnings = events_from_summary(run.summary)
    intervals = []
    if all(run.has(c) for c in d.HUMAN_FORCE):
        intervals = d.human_force_intervals(run.t, d.stack(run, d.HUMAN_FORCE), args.force_threshold)
    else:
        warnings.append(f"{run.source}: no fh_x_n/fh_y_n/fh_z_n columns, human-force shading skipped")
    t0, t1 = float(run.t[0]), float(run.t[-1])
    outside = [e for e in events if not t0 <= e.t_s <= t1]
    if outside:
        warnings.append(f"{len(outside)} event(s) outside the logged time {t0:g}..{t1:g} s not drawn "
                        f"(first at {outside[0].t_s:g} s)")
    for w in warnings:
        print(f"tools/plot: warning: {w}", file=sys.stderr)

    decor = TimeDecor(t_range=(t0, t1), force_intervals=intervals,
                      events=events)
    limits = tuple(args.rotor_limits) if args.rotor_limits else run.rotor_limits()
    ctx = Context(title=_title(run, args.title), decor=decor, rotor_limits=limits, dpi=args.dpi)

    out = Path(args.out) if args.out else run.default_out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PlotInputError(f"{out}: cannot create the output directory ({exc.strerror})") from None

    for spec in selected:
        fig = spec.build(run, ctx)
        path = out / f"{spec.name}.png"
        try:
            fig.savefig(path, dpi=args.dpi, **({"bbox_inches": "tight", "pad_inches": 0.15}
                                               if spec.crop else {}))
        except OSError as exc:
            raise PlotInputError(f"{path}: cannot be written ({exc.strerror})") from None
        print(path)
    return 0


def _plot_sweep(args) -> int:
    from .sweep import load_sweep, sweep_figure

    sweep = load_sweep(args.sweep)
    out = Path(args.out) if args.out else Path(args.sweep).resolve().parent
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PlotInputError(f"{out}: cannot create the output directory ({exc.strerror})") from None
    path = out / "sweep.png"
    fig = sweep_figure(sweep, args.title)
    try:
        fig.savefig(path, dpi=args.dpi)
    except OSError as exc:
        raise PlotInputError(f"{path}: cannot be written ({exc.strerror})") from None
    print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        return run_cli(argv)
    except PlotInputError as exc:
        print(f"tools/plot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
