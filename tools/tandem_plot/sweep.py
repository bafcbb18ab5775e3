"""sweep.png: a parameter sweep of `tandem sweep` (sweep.json): the compared metric against the
swept value, the baseline's and the limit's levels, each flight marked holds / does not hold /
crashed, the threshold's interval shaded (docs/worlds.md)."""
from __future__ import annotations

import json
import math
from pathlib import Path

from .data import PlotInputError


def load_sweep(path: str) -> dict:
    try:
        sweep = json.loads(Path(path).read_text())
    except OSError as exc:
        raise PlotInputError(f"--sweep {path}: cannot be read ({exc.strerror})") from None
    except ValueError as exc:
        raise PlotInputError(f"--sweep {path}: not JSON ({exc})") from None
    for key in ("key", "metric", "reference", "limit", "points"):
        if key not in sweep:
            raise PlotInputError(f"--sweep {path}: no '{key}': expected the sweep.json of `tandem sweep`")
    return sweep


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def sweep_figure(sweep: dict, title: str | None = None):
    import matplotlib.pyplot as plt

    points = [p for p in [*sweep["points"], *sweep.get("refined", [])] if _finite(p.get("x"))]
    if not points:
        raise PlotInputError(f"sweep of {sweep['key']}: no value with a number to plot it at")
    points.sort(key=lambda p: p["x"])
    metric = sweep["metric"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    xs = [p["x"] for p in points]
    ys = [p[metric] if _finite(p.get(metric)) and not p.get("crashed") else float("nan") for p in points]
    ax.plot(xs, ys, "-", color="0.6", zorder=1)
    for kind, colour, marker, label in (("holds", "tab:green", "o", "holds"), ("fails", "tab:orange", "s", "does not hold"),
                                       ("crashed", "tab:red", "x", "crashed")):
        chosen = [p for p in points if (p.get("crashed") if kind == "crashed" else
                                         (not p.get("crashed") and p["holds"] == (kind == "holds")))]
        if not chosen:
            continue
        top = max([y for y in ys if _finite(y)] + [sweep["limit"]]) * 1.05
        values = [p[metric] if kind != "crashed" and _finite(p.get(metric)) else top for p in chosen]
        ax.scatter([p["x"] for p in chosen], values, color=colour, marker=marker, label=label, zorder=3)
    ax.axhline(sweep["reference"], color="tab:blue", linestyle="--", label=f"baseline {sweep['reference']:.4g}")
    ax.axhline(sweep["limit"], color="tab:red", linestyle=":", label=f"{sweep.get('factor', 2):g} x baseline")
    found = sweep.get("threshold")
    if found and _finite(found.get("last_holding_x")) and _finite(found.get("first_failing_x")):
        lo, hi = sorted((found["last_holding_x"], found["first_failing_x"]))
        ax.axvspan(lo, hi, color="tab:red", alpha=0.15, label=f"threshold {lo:.4g}..{hi:.4g}")
    positive = all(x > 0 for x in xs)
    if positive and max(xs) / min(xs) >= 20:
        ax.set_xscale("log")
    ax.set_xlabel(sweep["key"] + ("" if all(isinstance(p["value"], (int, float)) for p in points) else " (length)"))
    ax.set_ylabel(metric)
    ax.set_title(title or f"{Path(sweep.get('scenario', '')).name}: {sweep['key']}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig
