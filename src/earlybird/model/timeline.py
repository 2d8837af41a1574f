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
    """One flight on the mission's clock: take-off and landing times, what it
    inspects and its energy.
    """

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


@dataclass(frozen=True)
class AreaProgress:
    """When a search area reaches a share of its value seen (None: never)."""

    area: str
    share: float
    round: int | None
    time_s: float | None


def area_progress(scenario: Scenario, plan: Plan, shares: tuple[float, ...] = (0.5, 1.0)
                  ) -> list[AreaProgress]:
    """For each search area and share: the round and the moment (the
    inspection that got there) its points' value seen first reaches that
    share of the area's value."""
    seen: dict[int, tuple[int, float]] = {}
    for f in flight_times(scenario, plan):
        for i, t in zip(f.targets, f.arrival_s, strict=True):
            if i not in seen or (f.round, t) < seen[i]:
                seen[i] = (f.round, t)
    out = []
    for area in scenario.areas:
        points = [i for i, t in enumerate(scenario.targets) if t.area == area.id]
        total = float(sum(scenario.targets[i].value for i in points))
        order = sorted((seen[i], scenario.targets[i].value) for i in points if i in seen)
        for share in shares:
            running, hit = 0.0, None
            for when, value in order:
                running += value
                if total > 0 and running >= share * total * (1 - 1e-9):
                    hit = when
                    break
            out.append(AreaProgress(area.id, share, None if hit is None else hit[0],
                                    None if hit is None else hit[1]))
    return out


def timeline_text(scenario: Scenario, plan: Plan) -> str:
    """The plan's flights as a table: drone, round, take-off, landing, targets, energy."""
    lines = [f"{'drone':<8} {'round':>5} {'takeoff':>10} {'landing':>10} {'targets':>8} "
             f"{'energy':>10}"]
    for f in flight_times(scenario, plan):
        drone = printable(scenario.drones[f.drone].id, 24)
        lines.append(f"{drone:<8} {f.round:>5} {clock_text(f.takeoff_s):>10} "
                     f"{clock_text(f.landing_s):>10} {len(f.targets):>8} {f.energy:>10.1f}")
    for p in area_progress(scenario, plan):
        when = ("never" if p.round is None
                else f"round {p.round}, {clock_text(p.time_s or 0.0)}")
        lines.append(f"area {printable(p.area, 24)}: {100 * p.share:.0f} % of its value seen: "
                     f"{when}")
    return "\n".join(lines)


def clock_text(seconds: float) -> str:
    """``seconds`` as H:MM:SS."""
    hours, rest = divmod(int(round(seconds)), 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"

