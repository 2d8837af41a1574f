"""Plotting helpers that take an ``ax`` (matplotlib is imported lazily)."""

from earlybird.plotting.flights import plot_coverage, plot_flights, save_plan_figure

__all__ = ["plot_coverage", "plot_flights", "save_plan_figure"]
