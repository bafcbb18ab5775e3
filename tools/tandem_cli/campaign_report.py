"""The outputs of `tandem campaign`: campaign.json (every cell), campaign.md (a stage x time
matrix of verdicts per kind, mode and vendor; counts; the worst cell) and campaign.png (a
heat map, stages x times, one panel per kind, mode and vendor).

matrix() and markdown() are pure, for tests; heatmap() needs matplotlib."""

import math
import os

from .report import write_json

SAFE_MARK = "ok"
UNSAFE_MARK = "UNSAFE"
# Short names of the criteria in the matrix cells.
SHORT = {"finite": "nan", "tilt": "tilt", "ground-contact": "ground", "touchdown": "touch",
         "crashed": "crash", "fly-away": "away", "tracking": "err", "exit-code": "exit",
         "diverged": "div", "ended": "end", "steps": "steps"}


def groups(records):
    """{(kind, mode, vendor): [records]} in first-seen order."""
    out = {}
    for record in records:
        out.setdefault((record["kind"], record["mode"], record["vendor"]), []).append(record)
    return out


def matrix(records):
    """(stages, times, {(stage, time): record}) of one group; the worst record per cell
    when a cell appears more than once (random campaigns)."""
    stages, times, cells = [], [], {}
    for record in records:
        stage, t_s = record["stage"], record["requested_t_s"]
        if stage not in stages:
            stages.append(stage)
        if t_s not in times:
            times.append(t_s)
        key = (stage, t_s)
        if key not in cells or _worse(record, cells[key]):
            cells[key] = record
    return stages, sorted(times), cells


def _worse(a, b):
    return (not a["safe"], a.get("score") or 0.0) > (not b["safe"], b.get("score") or 0.0)


def worst(records):
    return max(records, key=lambda r: (not r["safe"], r.get("score") or 0.0), default=None)


def cell_text(record):
    if record is None:
        return ""
    if record["safe"]:
        return SAFE_MARK
    return UNSAFE_MARK + " " + ",".join(SHORT.get(name, name) for name in record["failed"])


def _figure(value, unit, digits=2):
    return "-" if value is None else f"{value:.{digits}f} {unit}"


def _plain(number):
    return f"{number:.6f}".rstrip("0").rstrip(".")


def markdown(records, meta):
    safe = sum(1 for record in records if record["safe"])
    lines = ["# Fault campaign", "",
             f"Scenario `{meta.get('scenario')}` ({meta.get('duration_s'):g} s), "
             f"{'distributed (tandem run)' if meta.get('distributed') else 'in-process (tandem-sim)'}"
             f"; drop50 and corrupt last {meta.get('window_s'):g} s.", "",
             f"**{safe} of {len(records)} cells safe, {len(records) - safe} unsafe.**", "",
             "A cell is safe iff no crash (tilt <= 30 deg, no ground contact before the "
             "landing phase without a failsafe, touchdown <= 0.5 m/s), no fly-away (under a "
             "failsafe <= 1 m horizontally from and <= 1 m above where it engaged; without "
             "one, position error <= 1 m) and a normal end (exit code 0, not diverged, every "
             "step flown). Criteria in the cells: " +
             ", ".join(f"{short} = {name}" for name, short in SHORT.items()) + ".", ""]
    for (kind, mode, vendor), members in groups(records).items():
        stages, times, cells = matrix(members)
        count = sum(1 for record in members if record["safe"])
        lines += [f"## {kind}, {mode}, {vendor}: {count} of {len(members)} safe", ""]
        lines.append("| stage \\ t (s) | " + " | ".join(_plain(t) for t in times) + " |")
        lines.append("|---|" + "---|" * len(times))
        for stage in stages:
            lines.append(f"| {stage} | " +
                         " | ".join(cell_text(cells.get((stage, t))) for t in times) + " |")
        lines.append("")
    bad = worst(records)
    if bad is not None:
        figures = bad["figures"]
        lines += ["## Worst cell", "",
                  f"`{bad['spec']}` ({bad['stage']}, {bad['kind']}, t = "
                  f"{_plain(bad['requested_t_s'])} s, {bad['mode']}, {bad['vendor']}): "
                  f"**{bad['verdict']}**" +
                  (f" — {'; '.join(bad['reasons'])}" if bad["reasons"] else ""), "",
                  "| figure | value |", "|---|---|",
                  f"| max tilt | {_figure(figures.get('max_tilt_deg'), 'deg', 1)} |",
                  f"| touchdown speed | {_figure(figures.get('touchdown_speed_mps'), 'm/s')} |",
                  f"| max deviation under a failsafe | "
                  f"{_figure(figures.get('max_deviation_m'), 'm', 3)} |",
                  f"| max error without a failsafe | {_figure(figures.get('max_error_m'), 'm', 3)} |",
                  f"| fault effective at | {_figure(figures.get('effective_t_s'), 's', 3)} |",
                  f"| detection latency | {_figure(figures.get('detection_latency_s'), 's', 3)} |",
                  f"| run directory | `{bad['run_dir']}` |", ""]
    return "\n".join(lines)


def heatmap(records, path):
    """campaign.png: one panel per (kind, mode, vendor); colour = the cell's worst figure
    relative to its limit (0 green .. 1 at a limit .. 2 red); unsafe cells marked x."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    panels = list(groups(records).items())
    columns = min(2, len(panels)) or 1
    rows = max(1, math.ceil(len(panels) / columns))
    figure, axes = plt.subplots(rows, columns, figsize=(7.5 * columns, 0.55 * 7 * rows + 1.5),
                                squeeze=False, gridspec_kw={"wspace": 0.45, "hspace": 0.5})
    image = None
    for index, ((kind, mode, vendor), members) in enumerate(panels):
        axis = axes[index // columns][index % columns]
        stages, times, cells = matrix(members)
        values = np.full((len(stages), len(times)), np.nan)
        for (stage, t_s), record in cells.items():
            score = record.get("score")
            values[stages.index(stage), times.index(t_s)] = (
                min(2.0, score) if score is not None else (2.0 if not record["safe"] else 0.0))
        image = axis.imshow(values, cmap="RdYlGn_r", vmin=0.0, vmax=2.0, aspect="auto",
                            interpolation="nearest")
        for (stage, t_s), record in cells.items():
            if not record["safe"]:
                axis.text(times.index(t_s), stages.index(stage), "x", ha="center",
                          va="center", fontsize=11, fontweight="bold")
        axis.set_yticks(range(len(stages)), stages)
        step = max(1, len(times) // 24)
        axis.set_xticks(range(0, len(times), step), [_plain(t) for t in times[::step]],
                        rotation=90 if len(times) > 8 else 0, fontsize=8)
        axis.set_xlabel("fault time (s)")
        safe = sum(1 for record in members if record["safe"])
        axis.set_title(f"{kind}, {mode}, {vendor}: {safe}/{len(members)} safe", fontsize=10)
    for index in range(len(panels), rows * columns):
        axes[index // columns][index % columns].axis("off")
    if image is not None:
        bar = figure.colorbar(image, ax=axes, shrink=0.8)
        bar.set_label("worst figure / its limit (x: unsafe)")
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)


def write(out_dir, records, meta):
    safe = sum(1 for record in records if record["safe"])
    worst_record = worst(records)
    document = {**meta, "counts": {"total": len(records), "safe": safe,
                                   "unsafe": len(records) - safe},
                "worst": worst_record and {key: worst_record[key] for key in
                                           ("stage", "kind", "requested_t_s", "mode", "vendor",
                                            "spec", "verdict", "failed", "figures", "run_dir")},
                "cells": records}
    json_path = os.path.join(out_dir, "campaign.json")
    write_json(json_path, document)
    md_path = os.path.join(out_dir, "campaign.md")
    with open(md_path, "w", encoding="utf-8") as handle:
        handle.write(markdown(records, meta) + "\n")
    png_path = os.path.join(out_dir, "campaign.png")
    try:
        heatmap(records, png_path)
    except ImportError as error:
        png_path = None
        print(f"tandem campaign: no campaign.png: {error}")
    return {"json": json_path, "markdown": md_path, "png": png_path}
