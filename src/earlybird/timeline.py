"""When each drone takes off and lands in each round, and when each target is seen.

The clock is the one of ``formats.md`` (:func:`earlybird.metrics.flight_schedule`);
a target is inspected when the drone arrives at it.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass

from earlybird.metrics import flight_schedule
from earlybird.plan import Plan
from earlybird.scenario import Scenario


@dataclass(frozen=True)
class FlightTimes:
    drone: int
    round: int
    """1-based."""
    takeoff_s: float
    landing_s: float
    energy: float
    targets: tuple[int, ...]
    arrival_s: tuple[float, ...]


def flight_times(scenario: Scenario, plan: Plan) -> list[FlightTimes]:
    """Every flight of the plan with its times, by drone then round."""
    return [FlightTimes(drone=u, round=k + 1, takeoff_s=takeoff,
                        landing_s=takeoff + stats.duration_s, energy=stats.energy,
                        targets=tuple(flight),
                        arrival_s=tuple(float(takeoff + a) for a in stats.arrival_s))
            for u, k, flight, takeoff, stats in flight_schedule(scenario, plan.tours)]


def write_timeline_csv(scenario: Scenario, plan: Plan, path: str | os.PathLike[str]) -> None:
    """One row per event: take-off, each inspection, landing."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["drone", "round", "event", "target", "time_s"])
        for f in flight_times(scenario, plan):
            drone = scenario.drones[f.drone].id
            writer.writerow([drone, f.round, "takeoff", "", f"{f.takeoff_s:.1f}"])
            for t, when in zip(f.targets, f.arrival_s, strict=True):
                writer.writerow([drone, f.round, "inspect", scenario.targets[t].id,
                                 f"{when:.1f}"])
            writer.writerow([drone, f.round, "landing", "", f"{f.landing_s:.1f}"])


def timeline_text(scenario: Scenario, plan: Plan) -> str:
    lines = [f"{'drone':<8} {'round':>5} {'takeoff':>10} {'landing':>10} {'targets':>8} "
             f"{'energy':>10}"]
    for f in flight_times(scenario, plan):
        lines.append(f"{scenario.drones[f.drone].id:<8} {f.round:>5} {clock_text(f.takeoff_s):>10} "
                     f"{clock_text(f.landing_s):>10} {len(f.targets):>8} {f.energy:>10.1f}")
    return "\n".join(lines)


def clock_text(seconds: float) -> str:
    hours, rest = divmod(int(round(seconds)), 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"


def save_gantt(scenario: Scenario, plan: Plan, path: str) -> None:
    """A Gantt chart: one row per drone, one bar per flight (labelled with its round)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    flights = flight_times(scenario, plan)
    fig, ax = plt.subplots(figsize=(11, 0.6 * scenario.num_drones + 1.6))
    colours = plt.get_cmap("tab10" if scenario.num_drones <= 10 else "tab20")
    for f in flights:
        width = (f.landing_s - f.takeoff_s) / 60.0
        ax.barh(f.drone, width, left=f.takeoff_s / 60.0, color=colours(f.drone % colours.N),
                edgecolor="black", height=0.6)
        ax.text(f.takeoff_s / 60.0 + width / 2, f.drone, f"r{f.round}", ha="center",
                va="center", fontsize=7)
    ax.set_yticks(range(scenario.num_drones), [d.id for d in scenario.drones])
    ax.invert_yaxis()
    ax.set_xlabel("minutes from the first take-off")
    ax.set_title(f"{plan.algorithm}: flights by drone (recharge {scenario.recharge_s:g} s)")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
