"""One builder per figure. Each takes (RunData, Context) and returns a matplotlib Figure.

To add a figure: write a builder and append a FigureSpec to FIGURES (name = file stem,
required = the columns the builder reads without checking)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from . import derived as d
from .data import PlotInputError, RunData
from .events import TimeDecor

ACTUAL = dict(color="#1f5fa8", linewidth=1.3, label="actual")
DESIRED = dict(color="#d62728", linewidth=1.3, linestyle="--", label="desired")
ERROR = dict(color="#2b2b2b", linewidth=1.1)
DEG = 180.0 / np.pi

NORMALISATION_NOTE = (
    "Normalised error = e(t) / max over the run of e;  e = |desired \u2212 actual| (Euclidean norm "
    "of the 3-vector; angle differences wrapped to \u00b1180\u00b0).  1 marks the worst instant; "
    "the maximum is given on each panel.")


@dataclass
class Context:
    title: str
    decor: TimeDecor
    rotor_limits: tuple[float, float] | None = None
    dpi: int = 120


def _finish_time_axes(axes, ctx: Context, label_events_on=()) -> None:
    for ax in axes:
        ctx.decor.apply(ax, label_events=ax in label_events_on)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.tick_params(labelsize=8)


def _footer(fig: Figure, lines: list[str], fontsize: float = 8.5) -> float:
    """Write lines at the bottom of the figure; returns the figure fraction they take."""
    if not lines:
        return 0.0
    line_height = fontsize * 1.45 / 72.0 / fig.get_figheight()
    for i, line in enumerate(reversed(lines)):
        fig.text(0.01, 0.006 + i * line_height, line, ha="left", va="bottom", fontsize=fontsize)
    return 0.012 + len(lines) * line_height


def _legend(fig: Figure, handles, y: float) -> None:
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=9,
               frameon=False, bbox_to_anchor=(0.5, y))


# --------------------------------------------------------------------------------------------
# Fig. 5: states, desired vs actual, and normalised tracking errors


def fig5_states(run: RunData, ctx: Context) -> Figure:
    t = run.t
    fig = Figure(figsize=(15, 11), dpi=ctx.dpi)
    axes = fig.subplots(4, 3, sharex=True)
    v_ref, v_ref_source = d.velocity_reference(run)

    att = d.stack(run, d.ATTITUDE) * DEG
    att_des = d.stack(run, d.ATTITUDE_DES) * DEG
    pos = d.stack(run, d.POSITION)
    pos_ref = d.stack(run, d.POSITION_REF)
    vel = d.stack(run, d.VELOCITY)
    columns = [
        ("Orientation", ["\u03c6 (deg)", "\u03b8 (deg)", "\u03c8 (deg)"], att_des, att),
        ("Position", ["x (m)", "y (m)", "z (m)"], pos_ref, pos),
        ("Linear velocity" + ("" if v_ref_source == "logged" else f"  (desired = {v_ref_source})"),
         ["v$_x$ (m/s)", "v$_y$ (m/s)", "v$_z$ (m/s)"], v_ref, vel),
    ]
    for c, (heading, labels, desired, actual) in enumerate(columns):
        axes[0, c].set_title(heading, fontsize=11, fontweight="bold")
        for r in range(3):
            ax = axes[r, c]
            ax.plot(t, desired[:, r], **DESIRED)
            ax.plot(t, actual[:, r], **ACTUAL)
            ax.set_ylabel(labels[r], fontsize=9)

    errors = [
        ("orientation", d.orientation_error(run) * DEG, "deg",
         "\u0113$_\\eta$ = |\u03b7$_{des}$\u2212\u03b7| / max"),
        ("position", d.position_error(run), "m", "\u0113$_p$ = |p$_{ref}$\u2212p| / max"),
        ("velocity", d.velocity_error(run), "m/s", "\u0113$_v$ = |v$_{ref}$\u2212v| / max"),
    ]
    for c, (what, e, unit, ylabel) in enumerate(errors):
        ax = axes[3, c]
        normalised, peak = d.normalise(e)
        ax.plot(t, normalised, **ERROR)
        ax.set_ylim(-0.05, 1.08)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.set_xlabel("t (s)", fontsize=9)
        ax.text(0.99, 0.95, f"normalised {what} error\nmax = {peak:.3g} {unit}",
                transform=ax.transAxes, ha="right", va="top", fontsize=8,
                bbox=dict(boxstyle="round,pad=0.25", facecolor="white", alpha=0.8, linewidth=0.4))

    _finish_time_axes(axes.flat, ctx, label_events_on=list(axes[0]))
    handles = [Line2D([], [], **ACTUAL), Line2D([], [], **DESIRED)] + ctx.decor.legend_handles()
    fig.suptitle(ctx.title, fontsize=13, y=0.995)
    _legend(fig, handles, 0.975)
    bottom = _footer(fig, [NORMALISATION_NOTE] + ctx.decor.caption(width=190))
    fig.tight_layout(rect=(0, bottom, 1, 0.955), h_pad=0.6, w_pad=1.2)
    return fig


# --------------------------------------------------------------------------------------------
# Fig. 6: control inputs

INPUTS = [
    ("u_th_n", "U$_{th}$ (N)", "total thrust"),
    ("u_m1_nm", "U$_{m1}$ (N\u00b7m)", "rolling moment"),
    ("u_m2_nm", "U$_{m2}$ (N\u00b7m)", "pitching moment"),
    ("u_m3_nm", "U$_{m3}$ (N\u00b7m)", "yawing moment"),
]


def fig6_inputs(run: RunData, ctx: Context) -> Figure:
    t = run.t
    fig = Figure(figsize=(10, 10), dpi=ctx.dpi)
    axes = fig.subplots(len(INPUTS), 1, sharex=True)
    for ax, (name, ylabel, meaning) in zip(axes, INPUTS):
        ax.plot(t, run.col(name), color=ACTUAL["color"], linewidth=1.2)
        ax.set_ylabel(ylabel, fontsize=10)
        ax.text(0.005, 0.95, meaning, transform=ax.transAxes, ha="left", va="top", fontsize=8,
                color="#555555")
    axes[-1].set_xlabel("t (s)", fontsize=10)
    _finish_time_axes(axes, ctx, label_events_on=[axes[0]])
    fig.suptitle(f"{ctx.title} \u2014 control inputs", fontsize=12, y=0.995)
    handles = ctx.decor.legend_handles()
    if handles:
        _legend(fig, handles, 0.97)
    bottom = _footer(fig, ctx.decor.caption(width=125))
    fig.tight_layout(rect=(0, bottom, 1, 0.95 if handles else 0.97))
    return fig


# --------------------------------------------------------------------------------------------
# Fig. 4c: the path in 3D


def _equal_scale_limits(points: np.ndarray, min_fraction: float = 0.25, min_span: float = 0.5):
    """Per-axis limits with one scale (m per unit length) on all axes; flat axes are padded."""
    lo = np.nanmin(points, axis=0)
    hi = np.nanmax(points, axis=0)
    span = hi - lo
    target = np.maximum(span, max(min_fraction * float(span.max()), min_span)) * 1.08
    centre = (lo + hi) / 2.0
    return [(c - s / 2.0, c + s / 2.0) for c, s in zip(centre, target)], target


def fig4c_path(run: RunData, ctx: Context) -> Figure:
    pos = d.stack(run, d.POSITION)
    ref = d.stack(run, d.POSITION_REF)
    fig = Figure(figsize=(12, 7), dpi=ctx.dpi)
    ax = fig.add_subplot(projection="3d")
    finite = np.vstack([pos[np.all(np.isfinite(pos), axis=1)], ref[np.all(np.isfinite(ref), axis=1)]])
    if finite.size == 0:
        raise PlotInputError(f"{run.source}: no finite positions to draw the path")
    limits, spans = _equal_scale_limits(finite)
    floor = limits[2][0]
    ax.plot(pos[:, 0], pos[:, 1], np.full(len(pos), floor), color="#bbbbbb", linewidth=0.8,
            label="ground projection")
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], color=ACTUAL["color"], linewidth=2.2, label="actual")
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], color=DESIRED["color"], linestyle="--", linewidth=1.3,
            label="reference")
    valid = np.flatnonzero(np.all(np.isfinite(pos), axis=1))
    if valid.size:
        s, e = pos[valid[0]], pos[valid[-1]]
        ax.scatter(*s, color="#2ca02c", s=70, marker="o", depthshade=False, label="start", zorder=5)
        ax.scatter(*e, color="#111111", s=70, marker="s", depthshade=False, label="end", zorder=5)
    for setter, (lo, hi) in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), limits):
        setter(lo, hi)
    ax.set_box_aspect(tuple(spans / spans.max()))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=22, azim=-60)
    for axis, span in zip((ax.xaxis, ax.yaxis, ax.zaxis), spans / spans.max()):
        axis.set_major_locator(MaxNLocator(max(4, int(round(8 * span))), steps=[1, 2, 2.5, 5, 10]))
    ax.legend(loc="upper left", fontsize=9, bbox_to_anchor=(0.0, 0.95))
    t = run.t
    ax.set_title(f"{ctx.title} \u2014 path in 3D ({t[0]:.1f}\u2013{t[-1]:.1f} s, equal scale)",
                 fontsize=12)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.02, top=0.95)
    return fig


# --------------------------------------------------------------------------------------------
# Rotor speeds, human force, adaptive gains

def _rotor_limits(ax, series, limits) -> None:
    """Draw the speed limits: as lines when the data come near them, otherwise as a note of the
    margin (so that the rotor curves keep a readable scale)."""
    data = np.concatenate([np.asarray(s, float) for s in series])
    data = data[np.isfinite(data)]
    if not data.size:
        return
    lo, hi = limits
    d_lo, d_hi = float(data.min()), float(data.max())
    near = 0.5 * max(d_hi - d_lo, 1.0)  # then the speeds still fill at least half the panel
    y_lo = lo if d_lo - lo <= near else d_lo
    y_hi = hi if hi - d_hi <= near else d_hi
    pad = max(0.08 * (y_hi - y_lo), 5.0)
    ax.set_ylim(y_lo - pad, y_hi + pad)
    notes = []
    for value, tag, shown in ((hi, "\u03c9$_{max}$", y_hi == hi), (lo, "\u03c9$_{min}$", y_lo == lo)):
        if shown:
            ax.axhline(value, color="#555555", linestyle="-.", linewidth=0.9)
            ax.annotate(f"{tag} = {value:g}", xy=(1.0, value), xycoords=("axes fraction", "data"),
                        xytext=(-3, 2 if value == hi else -2), textcoords="offset points", ha="right",
                        va="bottom" if value == hi else "top", fontsize=7, color="#555555")
        else:
            margin = value - d_hi if value == hi else d_lo - value
            notes.append(f"{tag} = {value:g} rad/s ({margin:.0f} {'above the peak' if value == hi else 'below the lowest'})")
    if notes:
        ax.text(0.995, 0.04, "\n".join(notes), transform=ax.transAxes, ha="right", va="bottom",
                fontsize=7, color="#555555",
                bbox=dict(boxstyle="round,pad=0.2", facecolor="white", alpha=0.8, linewidth=0.3))


ROTOR_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"]


def rotors(run: RunData, ctx: Context) -> Figure:
    rotor_cols = run.rotor_columns()
    if not rotor_cols:
        raise PlotInputError(f"{run.source}: no rotor speed columns (expected w_<uav>_<rotor>_radps, "
                             "e.g. w_1_1_radps)")
    uavs = sorted({u for u, _, _ in rotor_cols})
    t = run.t
    n_panels = len(uavs) + 2
    fig = Figure(figsize=(11, 2.3 * n_panels + 1.0), dpi=ctx.dpi)
    axes = np.atleast_1d(fig.subplots(n_panels, 1, sharex=True))
    limits = ctx.rotor_limits
    for ax, uav in zip(axes, uavs):
        for _, rotor, name in (c for c in rotor_cols if c[0] == uav):
            ax.plot(t, run.col(name), linewidth=1.0, color=ROTOR_COLOURS[(rotor - 1) % len(ROTOR_COLOURS)],
                    label=f"rotor {rotor}")
        if limits:
            _rotor_limits(ax, [run.col(n) for u, _, n in rotor_cols if u == uav], limits)
        ax.set_ylabel(f"UAV {uav}\n\u03c9 (rad/s)", fontsize=9)
        ax.legend(loc="upper left", fontsize=7, ncol=4)
    if not limits:
        axes[0].set_title("rotor speed limits unknown (not in summary.json)", fontsize=8, color="#777777")

    ax_f = axes[len(uavs)]
    for name, colour, label in zip(d.HUMAN_FORCE, ("#d62728", "#2ca02c", "#1f77b4"),
                                   ("f$_{h,x}$", "f$_{h,y}$", "f$_{h,z}$")):
        ax_f.plot(t, run.col(name), color=colour, linewidth=1.1, label=label)
    ax_f.set_ylabel("human force (N)", fontsize=9)
    ax_f.legend(loc="best", fontsize=8, ncol=3)

    ax_k = axes[len(uavs) + 1]
    for name, colour in zip(("kv1", "kv2", "kv3"), ("#d62728", "#2ca02c", "#1f77b4")):
        ax_k.plot(t, run.col(name), color=colour, linewidth=1.1, label=f"k$_{{v{name[-1]}}}$")
    ax_k.set_ylabel("adaptive gains", fontsize=9)
    ax_k.legend(loc="best", fontsize=8, ncol=3)
    ax_k.set_xlabel("t (s)", fontsize=10)

    _finish_time_axes(axes, ctx, label_events_on=[axes[0]])
    fig.suptitle(f"{ctx.title} \u2014 rotor speeds, human force, adaptive gains", fontsize=12, y=0.995)
    handles = ctx.decor.legend_handles()
    if handles:
        _legend(fig, handles, 0.975)
    bottom = _footer(fig, ctx.decor.caption(width=135))
    fig.tight_layout(rect=(0, bottom, 1, 0.955 if handles else 0.98))
    return fig


# --------------------------------------------------------------------------------------------
# Latency histograms per hop (recordings only)


def latency(run: RunData, ctx: Context) -> Figure:
    from .latency import hop_latencies_us

    if run.recording is None:
        raise PlotInputError(f"{run.source}: latency histograms need a recording (tools/plot "
                             f"--recording FILE); a trajectory.csv has no per-sample stamps")
    hops = hop_latencies_us(run.recording)
    cols = 4
    rows = (len(hops) + cols - 1) // cols
    fig = Figure(figsize=(16, 3.6 * rows + 0.8), dpi=ctx.dpi)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (label, values) in zip(axes, hops):
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("latency (µs)", fontsize=8)
        ax.tick_params(labelsize=8)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        if values.size == 0:
            ax.text(0.5, 0.5, "no samples", ha="center", va="center", transform=ax.transAxes)
            continue
        p50, p99 = np.percentile(values, [50, 99])
        # Up to the 99.9th percentile: a few outliers (a descheduled process) would squash
        # the rest into one bin; how many lie beyond is written on the panel.
        hi = max(float(np.percentile(values, 99.9)), float(values.min()) + 1.0)
        lo = min(0.0, float(values.min()))
        ax.hist(values, bins=60, range=(lo, hi), color="#1f5fa8", alpha=0.85)
        ax.set_yscale("log")
        ax.set_ylabel("samples", fontsize=8)
        for q, style in ((p50, "--"), (p99, ":")):
            ax.axvline(q, color="#d62728", linestyle=style, linewidth=1.1)
        beyond = int(np.sum(values > hi))
        ax.text(0.98, 0.95, f"n {values.size}\np50 {p50:.0f} µs\np99 {p99:.0f} µs\n"
                f"max {values.max():.0f} µs" + (f"\n{beyond} beyond axis" if beyond else ""),
                transform=ax.transAxes, ha="right", va="top", fontsize=8,
                bbox=dict(facecolor="white", edgecolor="none", alpha=0.85))
    for ax in axes[len(hops):]:
        ax.set_visible(False)
    fig.suptitle(f"{ctx.title} — latency per hop (source stamps at the same step; "
                 f"dashed p50, dotted p99; wall clock on a shared machine)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return fig


# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FigureSpec:
    name: str
    build: Callable[[RunData, Context], Figure]
    required: tuple[str, ...]
    description: str
    crop: bool = True  # save with a tight bounding box (off for 3D axes, whose labels it clips)
    recording_only: bool = False  # needs the per-sample data of a recording


T = ("t_s",)
FIGURES: list[FigureSpec] = [
    FigureSpec("fig5_states", fig5_states,
               T + d.ATTITUDE + d.ATTITUDE_DES + d.POSITION + d.POSITION_REF + d.VELOCITY,
               "orientation/position/velocity, desired vs actual, normalised errors (paper Fig. 5)"),
    FigureSpec("fig6_inputs", fig6_inputs, T + tuple(name for name, _, _ in INPUTS),
               "U_th and the three moments (paper Fig. 6)"),
    FigureSpec("fig4c_path", fig4c_path, T + d.POSITION + d.POSITION_REF,
               "path in 3D, actual and reference (paper Fig. 4c)", crop=False),
    FigureSpec("rotors", rotors, T + d.HUMAN_FORCE + ("kv1", "kv2", "kv3"),
               "rotor speeds with limits, human force, adaptive gains"),
    FigureSpec("latency", latency, (), "latency histogram per hop of the chain (recordings only)",
               recording_only=True),
]


def figure_names() -> list[str]:
    return [f.name for f in FIGURES]
