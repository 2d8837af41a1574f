"""A Gantt chart of a plan: one row per drone, one bar per flight."""

from __future__ import annotations

import os
from typing import Any

from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.model.timeline import flight_times
from earlybird.plotting._figure import drone_colour, label, new_figure, save_figure


def plot_gantt(scenario: Scenario, plan: Plan, ax: Any) -> Any:
    """Draw the flights on ``ax``: bars from take-off to landing, labelled by round."""
    for f in flight_times(scenario, plan):
        width = (f.landing_s - f.takeoff_s) / 60.0
        ax.barh(f.drone, width, left=f.takeoff_s / 60.0, color=drone_colour(f.drone),
                edgecolor="black", height=0.6)
        ax.text(f.takeoff_s / 60.0 + width / 2, f.drone, f"r{f.round}", ha="center",
                va="center", fontsize=7)
    ax.set_yticks(range(scenario.num_drones), [label(d.id) for d in scenario.drones])
    ax.invert_yaxis()
    ax.set_xlabel("minutes from the first take-off")
    ax.set_title(label(f"{plan.algorithm}: flights by drone (recharge "
                       f"{scenario.recharge_s:g} s)"))
    ax.grid(axis="x", alpha=0.3)
    return ax


def save_gantt(scenario: Scenario, plan: Plan, path: str | os.PathLike[str]) -> None:
    """The Gantt chart as a PNG file."""
    fig = new_figure(figsize=(11, 0.6 * scenario.num_drones + 1.6))
    plot_gantt(scenario, plan, fig.subplots())
    fig.tight_layout()
    save_figure(fig, path)
