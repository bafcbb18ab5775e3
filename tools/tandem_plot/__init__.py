"""Plotting of Tandem runs: the paper's Fig. 4c, 5 and 6 plus rotor speeds.

Layout:
  data.py     data sources (run directory with trajectory.csv + summary.json) -> RunData
  derived.py  quantities computed from the logged columns (errors, references, intervals)
  events.py   failsafe/fault events from summary.json and the time-axis decorations
  figures.py  one function per figure, registered in FIGURES
  cli.py      the command line (tools/plot)
"""

from .data import PlotInputError, RunData, load_run

__all__ = ["PlotInputError", "RunData", "load_run"]
