"""A progress line for long commands (`tandem run`, benchmarks): one line on a terminal,
rewritten in place, e.g. `sim 12.3 / 25.0 s  49%  3150 steps/s`; nothing at all when the
stream is not a terminal (a log file, a pipe, CI), so output that is kept stays clean.

    with Progress(total=25.0, unit="s", label="sim") as bar:
        bar.update(done=12.3, rate=3150.0, rate_unit="steps/s")

`rate` may be left out: the helper then derives it from successive `done` values (per wall
second, times `rate_scale`, e.g. the steps per sim second)."""

import os
import sys
import time

CLEAR_TO_END = "\x1b[K"


def interactive(stream):
    """True when `stream` is a terminal that can redraw a line."""
    try:
        return stream.isatty() and os.environ.get("TERM", "") != "dumb"
    except (AttributeError, ValueError):
        return False


class Progress:
    def __init__(self, total=None, unit="", label="", stream=None, min_interval_s=0.2,
                 rate_scale=1.0, rate_unit="/s", enabled=None, clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = interactive(self.stream) if enabled is None else enabled
        self.total, self.unit, self.label = total, unit, label
        self.min_interval_s = min_interval_s
        self.rate_scale, self.rate_unit = rate_scale, rate_unit
        self._clock = clock
        self._last_draw = None
        self._shown = False
        self._start = None  # (wall, done) of the first update: the rate's origin

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def update(self, done, rate=None, rate_unit=None, extra="", force=False):
        """Show `done` (of `total`); redrawn at most every min_interval_s unless forced."""
        if not self.enabled or done is None:
            return
        now = self._clock()
        if self._start is None:
            self._start = (now, done)
        if rate is None and now > self._start[0]:
            rate = (done - self._start[1]) / (now - self._start[0]) * self.rate_scale
        if not force and self._last_draw is not None and now - self._last_draw < self.min_interval_s:
            return
        self._last_draw = now
        self.stream.write("\r" + self.text(done, rate, rate_unit or self.rate_unit, extra)
                          + CLEAR_TO_END)
        self.stream.flush()
        self._shown = True

    def text(self, done, rate=None, rate_unit=None, extra=""):
        unit = f" {self.unit}" if self.unit else ""
        parts = [f"{self.label} " if self.label else ""]
        if self.total:
            parts.append(f"{done:.1f} / {self.total:.1f}{unit}  {min(done / self.total, 1.0):4.0%}")
        else:
            parts.append(f"{done:.1f}{unit}")
        if rate is not None:
            parts.append(f"  {rate:.0f} {rate_unit or self.rate_unit}")
        if extra:
            parts.append(f"  {extra}")
        return "".join(parts)

    def close(self):
        """Erase the line, so that what follows starts on a clean line."""
        if self.enabled and self._shown:
            self.stream.write("\r" + CLEAR_TO_END)
            self.stream.flush()
            self._shown = False
