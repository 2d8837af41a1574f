"""When each drone takes off and lands in each round, and when each target is seen.

The clock is the one of ``formats.md`` (:func:`earlybird.metrics.flight_schedule`);
a target is inspected when the drone arrives at it.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass

from earlybird.errors import printable
from earlybird.io.files import atomic_path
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
            for u, k, flight, takeoff, stats
            in flight_schedule(scenario, plan.tours, plan.fixed_rounds)]


def csv_cell(text: str) -> str:
    """An id as a CSV cell that a spreadsheet shows as text: a leading ``=``,
    ``+``, ``-``, ``@``, tab or carriage return would make it a formula
    (CSV injection), so such a cell gets a leading ``'``."""
    return f"'{text}" if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text


def write_timeline_csv(scenario: Scenario, plan: Plan, path: str | os.PathLike[str]) -> None:
    """One row per event: take-off, each inspection, landing (written atomically)."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["drone", "round", "event", "target", "time_s"])
        for f in flight_times(scenario, plan):
            drone = csv_cell(scenario.drones[f.drone].id)
            writer.writerow([drone, f.round, "takeoff", "", f"{f.takeoff_s:.1f}"])
            for t, when in zip(f.targets, f.arrival_s, strict=True):
                writer.writerow([drone, f.round, "inspect", csv_cell(scenario.targets[t].id),
                                 f"{when:.1f}"])
            writer.writerow([drone, f.round, "landing", "", f"{f.landing_s:.1f}"])


def timeline_text(scenario: Scenario, plan: Plan) -> str:
    lines = [f"{'drone':<8} {'round':>5} {'takeoff':>10} {'landing':>10} {'targets':>8} "
             f"{'energy':>10}"]
    for f in flight_times(scenario, plan):
        drone = printable(scenario.drones[f.drone].id, 24)
        lines.append(f"{drone:<8} {f.round:>5} {clock_text(f.takeoff_s):>10} "
                     f"{clock_text(f.landing_s):>10} {len(f.targets):>8} {f.energy:>10.1f}")
    return "\n".join(lines)


def clock_text(seconds: float) -> str:
    hours, rest = divmod(int(round(seconds)), 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"

