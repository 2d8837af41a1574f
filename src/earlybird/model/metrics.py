"""Metrics of a plan, exactly as ``earlybird.plan/1`` defines them.

All are recomputed from the tours alone: a tour is a drone's flight, the
targets in visiting order, leaving from and returning to its depot.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from earlybird.model.distances import Legs
from earlybird.model.scenario import Scenario

if TYPE_CHECKING:
    from earlybird.model.plan import Plan

Flight = Sequence[int]
"""Target indices in visiting order."""
Tours = Sequence[Sequence[Flight]]
"""tours[u][k]: drone u's flight in round k+1."""


@dataclass(frozen=True)
class FlightStats:
    """Geometry and cost of one flight."""

    distance_m: float
    hover_s: float
    energy: float
    duration_s: float
    arrival_s: NDArray[np.float64]
    """Seconds from take-off until the drone reaches each target of the flight."""
    energy_members: tuple[float, ...] = ()
    """In wind: the energy under each member of the round's forecast, the
    nominal first (``energy`` is the nominal); empty in still air."""

    @property
    def worst_energy(self) -> float:
        """The energy the battery must hold: the largest over the members."""
        return max(self.energy_members) if self.energy_members else self.energy


def flight_stats(scenario: Scenario, drone: int, flight: Flight,
                 flown: bool = False, round_index: int = 0) -> FlightStats:
    """Length, hover, energy, duration and arrival times of one flight.

    ``round_index``: the flight's round (from 0), whose forecast prices it in
    wind (:attr:`Scenario.windy`): ``energy`` at the nominal wind, and
    ``energy_members`` under every member (infinite where a leg needs an
    airspeed above the drone's limit).

    ``flown``: a flight of the plan's ``fixed_rounds``, as it was flown. A
    leg that the scenario's airspace now blocks (a zone drawn after that
    round) then counts at its straight length, the way it was flown, rather
    than as no path at all (infinite): history stays finite. Planned flights
    keep the infinite length, which the checker reports.
    """
    spec = scenario.drones[drone]
    idx = np.asarray(flight, dtype=np.intp)
    nodes = scenario.flight_nodes(drone, idx)
    legs = scenario.legs.along(nodes)
    if flown and not np.isfinite(legs).all():
        straight = Legs(scenario.legs.points).along(nodes)
        legs = np.where(np.isfinite(legs), legs, straight)
    hover = scenario.hover_s[idx]
    distance = float(legs.sum())
    hover_total = float(hover.sum())
    members: tuple[float, ...] = ()
    if scenario.windy and len(idx):
        members = tuple(float(e) for e in scenario.wind_costs.flight_energy(
            drone, round_index, idx))
        if flown and not np.isfinite(members[0]):
            members = ()  # flown as recorded: history stays finite
    energy = members[0] if members else float(
        scenario.energy.tour_energy(distance, hover_total, spec))
    if scenario.terrain is not None and len(idx):
        climb = terrain_energy(scenario, drone, nodes, legs)
        energy += climb
        members = tuple(e + climb for e in members)
    # Arrival at target j: legs 0..j flown and the hovers of targets 0..j-1.
    arrival = np.cumsum(legs[:-1]) / spec.speed_mps + np.concatenate(
        ([0.0], np.cumsum(hover)[:-1])
    )
    return FlightStats(
        distance_m=distance,
        hover_s=hover_total,
        energy=energy,
        duration_s=distance / spec.speed_mps + hover_total,
        arrival_s=arrival,
        energy_members=members,
    )


def terrain_energy(scenario: Scenario, drone: int, nodes: NDArray[np.intp],
                   legs: NDArray[np.float64]) -> float:
    """The climb term of the flight through ``nodes`` (depot first and last)
    over the scenario's terrain, piece by piece as flown (the legs' paths,
    around zones included): climb_cost * (agl_m + metres climbed) +
    descent_cost * (agl_m + metres descended), take-off and landing
    included (formats.md); inf where the path leaves the known ground, and
    0 for a leg no path joins (``legs`` infinite: the flight is infeasible
    anyway)."""
    from earlybird.model.terrain import climb_costs

    terrain = scenario.terrain
    assert terrain is not None
    if not np.isfinite(legs).all():
        return 0.0
    c, d = climb_costs(scenario.energy, scenario.drones[drone])
    up, down = terrain.climb(scenario.legs.polyline(nodes))
    if not (np.isfinite(up) and np.isfinite(down)):
        return float("inf")
    return c * (terrain.agl_m + up) + d * (terrain.agl_m + down)


def flight_schedule(scenario: Scenario, tours: Tours, fixed_rounds: int = 0
                    ) -> Iterator[tuple[int, int, Flight, float, FlightStats]]:
    """(drone, round index from 0, flight, take-off time, stats) of every flight
    (those of rounds 1..``fixed_rounds`` as flown: :func:`flight_stats`).

    The clock of ``formats.md``: a drone's flight k starts when its flight
    k-1 ended plus ``recharge_s``; a round in which it does not fly takes no
    time.
    """
    for u, drone_rounds in enumerate(tours):
        clock, flown = 0.0, False
        for k, flight in enumerate(drone_rounds):
            if len(flight) == 0:
                continue
            if flown:
                clock += scenario.recharge_s
            flown = True
            stats = flight_stats(scenario, u, flight, flown=k < fixed_rounds, round_index=k)
            yield u, k, flight, clock, stats
            clock += stats.duration_s


@dataclass(frozen=True)
class Metrics:
    """The plan metrics of ``formats.md``, field for field."""

    weighted_coverage: float
    total_coverage: int
    accumulative_coverage: int
    new_per_round: list[int]
    avg_delay_rounds: float
    avg_delay_s: float
    completion_round: int
    energy_total: float
    flight_time_s: float

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def inspection_rounds(scenario: Scenario, tours: Tours) -> NDArray[np.intp]:
    """tau_i: the first round in which each target is inspected; N+1 when never."""
    tau = np.full(scenario.num_targets, scenario.rounds + 1, dtype=np.intp)
    for drone_rounds in tours:
        for k, flight in enumerate(drone_rounds):
            idx = np.asarray(flight, dtype=np.intp)
            tau[idx] = np.minimum(tau[idx], k + 1)
    return tau


def weighted_coverage(scenario: Scenario, tau: NDArray[np.intp]) -> float:
    """Eq. (1)/(9): sum_i value_i * w(tau_i), with w(N+1) = 0."""
    w = np.append(scenario.round_weights, 0.0)
    return float(np.dot(scenario.values, w[tau - 1]))


def compute_metrics(scenario: Scenario, tours: Tours, fixed_rounds: int = 0) -> Metrics:
    """Every metric of ``formats.md`` from the tours alone.

    A target visited more than once counts at its first round and its first
    arrival; the checker reports such plans as violations.

    Parameters
    ----------
    scenario
        The scenario the tours fly.
    tours
        ``tours[u][k]``: the target indices drone u visits in round k + 1,
        in order.
    fixed_rounds
        Rounds 1..``fixed_rounds`` are what was flown (a mission in
        progress): their energies are computed as flown
        (:func:`flight_stats`).

    Returns
    -------
    Metrics
        W(N), coverage per round, delays in rounds and seconds, completion
        round, flight time and energy.
    """
    n_rounds = scenario.rounds
    tau = inspection_rounds(scenario, tours)
    when = np.full(scenario.num_targets, np.inf)
    when_round = np.full(scenario.num_targets, n_rounds + 1, dtype=np.intp)
    energy_total = flight_time = 0.0
    for _, k, flight, takeoff, stats in flight_schedule(scenario, tours, fixed_rounds):
        idx = np.asarray(flight, dtype=np.intp)
        arrival = takeoff + stats.arrival_s
        # The inspection time is that of the first inspection (round tau).
        better = (k + 1 < when_round[idx]) | ((k + 1 == when_round[idx]) & (arrival < when[idx]))
        when[idx[better]] = arrival[better]
        when_round[idx[better]] = k + 1
        energy_total += stats.energy
        flight_time += stats.duration_s
    inspected = tau <= n_rounds
    completion = int(tau[inspected].max()) if inspected.any() else 0
    new_per_round = np.bincount(tau[inspected] - 1, minlength=completion)
    # Eq. (3): A(N) = sum_k (N - k + 1) delta(k), a count.
    accumulative = int(np.dot(np.arange(n_rounds, n_rounds - completion, -1),
                              new_per_round))
    return Metrics(
        weighted_coverage=weighted_coverage(scenario, tau),
        total_coverage=int(inspected.sum()),
        accumulative_coverage=accumulative,
        new_per_round=[int(x) for x in new_per_round],
        avg_delay_rounds=float(tau.mean()),
        avg_delay_s=float(when[inspected].mean()) if inspected.any() else 0.0,
        completion_round=completion,
        energy_total=energy_total,
        flight_time_s=flight_time,
    )


@dataclass(frozen=True)
class TightestFlight:
    """The flight still to fly with the least battery left (:func:`tightest_flight`)."""

    drone: int
    round: int
    """1-based."""
    battery_left: float
    """The share of the drone's battery left after it (in wind: under its
    round's worst member)."""


def tightest_flight(scenario: Scenario, plan: Plan) -> TightestFlight | None:
    """The flight still to fly with the least battery left (in wind: under its
    round's worst member); None when none is left to fly."""
    best: tuple[float, int, int] | None = None
    for u, k, flight in plan.flights():
        if k < plan.fixed_rounds:  # flown: its energy is a fact, not a margin
            continue
        left = 1.0 - flight_stats(scenario, u, flight, round_index=k).worst_energy / (
            scenario.drones[u].battery)
        if best is None or left < best[0]:
            best = (left, u, k)
    if best is None:
        return None
    left, u, k = best
    return TightestFlight(u, k + 1, left)
