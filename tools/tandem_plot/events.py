"""Run events (summary.json) and the decorations every time axis gets.

Events: summary["failsafe_events"] = [{t_s, step, service, input, from, to, reason}] and
summary["faults"] = [{kind, target, t_s}], both optional. Each becomes a vertical line.
Human-force intervals become a light shaded band."""
from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field

from matplotlib.lines import Line2D
from matplotlib.patches import Patch

FORCE_SHADE = dict(color="#f5c26b", alpha=0.28, linewidth=0, zorder=0)
EVENT_STYLE = {
    "failsafe": dict(color="#c0392b", linestyle="--", linewidth=1.0, zorder=1),
    "fault": dict(color="#7d3c98", linestyle=":", linewidth=1.3, zorder=1),
}
EVENT_LEGEND = {"failsafe": "failsafe transition", "fault": "fault injected"}


@dataclass(frozen=True)
class Event:
    t_s: float
    kind: str  # "failsafe" or "fault"
    label: str  # short, e.g. "position-ctrl: active→standby"
    detail: str = ""  # e.g. the failsafe reason


def _time(entry) -> float | None:
    if not isinstance(entry, dict):
        return None
    try:
        t = float(entry.get("t_s"))
    except (TypeError, ValueError):
        return None
    return t if math.isfinite(t) else None


def events_from_summary(summary: dict, source: str = "summary.json") -> tuple[list[Event], list[str]]:
    """Events sorted by time, plus warnings about entries that could not be used."""
    events: list[Event] = []
    warnings: list[str] = []
    for key, kind in (("failsafe_events", "failsafe"), ("faults", "fault")):
        if key not in summary:
            continue
        entries = summary[key]
        if not isinstance(entries, list):
            warnings.append(f"{source}: '{key}' is not a list, ignored")
            continue
        for i, entry in enumerate(entries):
            t = _time(entry)
            if t is None:
                warnings.append(f"{source}: {key}[{i}] has no numeric 't_s', ignored")
                continue
            if kind == "failsafe":
                label = f"{entry.get('service', '?')}: {entry.get('from', '?')}\u2192{entry.get('to', '?')}"
                reason, cause = str(entry.get("reason") or ""), str(entry.get("input") or "")
                detail = f"{cause}: {reason}" if cause and reason else (reason or cause)
            else:
                label = f"{entry.get('kind', 'fault')} \u2192 {entry.get('target', '?')}"
                detail = ""
            events.append(Event(t, kind, label, detail))
    events.sort(key=lambda e: e.t_s)
    return events, warnings


@dataclass
class TimeDecor:
    """What is drawn on every time axis: force intervals (shaded) and events (vertical lines)."""

    t_range: tuple[float, float]
    force_intervals: list[tuple[float, float]] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    shade_force: bool = True

    def visible_events(self) -> list[Event]:
        lo, hi = self.t_range
        return [e for e in self.events if lo <= e.t_s <= hi]

    def apply(self, ax, label_events: bool = False) -> None:
        """Shade the force intervals and draw the events; label_events adds the event numbers
        (the numbers refer to caption())."""
        if self.shade_force:
            for t0, t1 in self.force_intervals:
                ax.axvspan(t0, t1, **FORCE_SHADE)
        for number, e in enumerate(self.visible_events(), 1):
            ax.axvline(e.t_s, **EVENT_STYLE[e.kind])
            if label_events:
                ax.annotate(str(number), xy=(e.t_s, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(0, -3 - 10 * ((number - 1) % 3)), textcoords="offset points",
                            fontsize=7, fontweight="bold", va="top", ha="center",
                            color=EVENT_STYLE[e.kind]["color"],
                            bbox=dict(boxstyle="round,pad=0.12", facecolor="white", edgecolor="none",
                                      alpha=0.85))
        ax.set_xlim(*self.t_range)

    def caption(self, width: int = 150, max_events: int = 16) -> list[str]:
        """Wrapped lines "Events: [1] 15.00 s fault drop → state  [2] ..." ([] without events)."""
        events = self.visible_events()
        if not events:
            return []
        items = []
        for number, e in enumerate(events[:max_events], 1):
            kind = "failsafe" if e.kind == "failsafe" else "fault"
            text = f"[{number}] {e.t_s:.2f} s {kind} {e.label}"
            items.append(text + (f" ({e.detail})" if e.detail else ""))
        if len(events) > max_events:
            items.append(f"... and {len(events) - max_events} more")
        lines = ["Events:"]
        for item in items:  # whole items per line where they fit
            if len(lines[-1]) + 3 + len(item) > width and lines[-1] != "Events:":
                lines.append("")
            lines[-1] = f"{lines[-1]}   {item}" if lines[-1] else item
        return [piece for line in lines
                for piece in textwrap.wrap(line, width=width, break_on_hyphens=False)]

    def legend_handles(self) -> list:
        handles = []
        if self.shade_force and self.force_intervals:
            handles.append(Patch(facecolor=FORCE_SHADE["color"], alpha=0.5, label="human force applied"))
        for kind in ("failsafe", "fault"):
            if any(e.kind == kind for e in self.visible_events()):
                style = EVENT_STYLE[kind]
                handles.append(Line2D([], [], color=style["color"], linestyle=style["linestyle"],
                                      linewidth=style["linewidth"], label=EVENT_LEGEND[kind]))
        return handles
