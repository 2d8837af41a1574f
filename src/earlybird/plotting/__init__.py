"""Plotting helpers that take an ``ax`` (matplotlib is imported lazily)."""

from earlybird.plotting.flights import plot_coverage, plot_flights, save_plan_figure
from earlybird.plotting.gantt import plot_gantt, save_gantt

__all__ = ["plot_coverage", "plot_flights", "plot_gantt", "save_gantt", "save_plan_figure"]
