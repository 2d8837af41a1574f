"""When each drone takes off and lands in each round, and when each target is seen.

The clock is the one of ``formats.md`` (:func:`earlybird.model.metrics.flight_schedule`);
a target is inspected when the drone arrives at it. The CSV of these
events is written by :func:`earlybird.io.timeline.write_timeline_csv`.
"""

from __future__ import annotations

from dataclasses import dataclass

from earlybird.errors import printable
from earlybird.model.metrics import flight_schedule
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario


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

