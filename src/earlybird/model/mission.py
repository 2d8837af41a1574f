"""A mission in progress: rounds already flown, drones that come and go, targets
that become known (formats.md, "Optional keys: a mission in progress").

A scenario says which rounds each drone may fly (``rounds_available``) and
from which round each target may be inspected (``release_round``); a plan
says how many of its first rounds are facts (``fixed_rounds`` k). Solvers
never see the facts: :func:`future_problem` turns (scenario, the k rounds
flown) into the scenario of rounds k+1..N alone (the targets not inspected
yet, each drone's window and each release shifted by k, the weights of
rounds k+1..N kept: absolute rounds), every solver plans that, and
:func:`join` puts the flown rounds back in front. Weighted coverage is
additive over targets, so the best plan of the future problem is the best
continuation of the facts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.model.scenario import Scenario
from earlybird.model.wind import Wind

Tours = Sequence[Sequence[Sequence[int]]]


def released_only(scenario: Scenario, tours: Tours, first_round: int = 1
                  ) -> list[list[list[int]]]:
    """Each flight without the targets not yet released in its round (flights
    shortcut them: never longer), and no flight where its drone may not fly.
    ``tours[u][k]`` is the flight of round ``first_round + k``."""
    release, available = scenario.release, scenario.available
    out = []
    for u, rounds in enumerate(tours):
        flights: list[list[int]] = []
        for k, flight in enumerate(rounds):
            n = first_round + k  # 1-based round
            if n > scenario.rounds or not available[u, n - 1]:
                flights.append([])
                continue
            flights.append([int(i) for i in flight if release[int(i)] <= n])
        out.append(flights)
    return out


@dataclass(frozen=True)
class Future:
    """The scenario of rounds k+1..N, and how its targets map back."""

    scenario: Scenario | None
    """None when nothing is left to plan (every target inspected, or no round left)."""
    targets: NDArray[np.intp]
    """targets[j]: the index in the full scenario of the future's target j."""
    fixed_rounds: int
    history: tuple[tuple[tuple[int, ...], ...], ...]
    """The flown rounds, per drone (k flights each), full-scenario indices."""

    def to_future(self, tours: Tours) -> list[list[list[int]]]:
        """Full-scenario tours of rounds k+1..N (``tours[u][0]`` is round k+1)
        in the future's indices; targets it does not hold are dropped."""
        where = np.full(int(self.targets.max(initial=-1)) + 2, -1, dtype=np.intp)
        where[self.targets] = np.arange(len(self.targets))
        out = []
        for rounds in tours:
            out.append([[int(where[i]) for i in flight if i < len(where) - 1 and where[i] >= 0]
                        for flight in rounds])
        return out

    def join(self, future_tours: Tours) -> list[list[list[int]]]:
        """History then the future's flights, in full-scenario indices."""
        k = self.fixed_rounds
        out = []
        for u, history in enumerate(self.history):
            rounds = [list(f) for f in history] + [[] for _ in range(k - len(history))]
            if u < len(future_tours):
                rounds += [[int(self.targets[j]) for j in f] for f in future_tours[u]]
            out.append(rounds)
        return out


def future_problem(scenario: Scenario, history: Tours, fixed_rounds: int) -> Future:
    """The scenario of rounds k+1..N given the k rounds flown (module docstring)."""
    k = int(fixed_rounds)
    if not 0 <= k <= scenario.rounds:
        raise ValueError(f"fixed_rounds: must be in [0, {scenario.rounds}], got {k}")
    flown = np.zeros(scenario.num_targets, dtype=bool)
    kept: list[tuple[tuple[int, ...], ...]] = []
    for u in range(scenario.num_drones):
        rounds = history[u] if u < len(history) else []
        if any(len(f) for f in rounds[k:]):
            raise ValueError(f"drone {scenario.drones[u].id!r}: the history has flights after "
                             f"round {k}")
        kept.append(tuple(tuple(int(i) for i in f) for f in rounds[:k]))
        for flight in rounds[:k]:
            flown[np.asarray(flight, dtype=np.intp)] = True
    targets = np.flatnonzero(~flown)
    n_future = scenario.rounds - k
    drones = []
    for u, drone in enumerate(scenario.drones):
        window = np.flatnonzero(scenario.available[u, k:])
        span = (int(window[0]) + 1, int(window[-1]) + 1) if len(window) else (1, 0)
        full = span == (1, n_future)
        drones.append(replace(drone, rounds_available=None if full else span))
    future_targets = tuple(
        replace(scenario.targets[i], release_round=max(1, scenario.targets[i].release_round - k))
        for i in targets)
    if not len(targets) or n_future == 0:
        return Future(scenario=None, targets=targets, fixed_rounds=k, history=tuple(kept))
    weights = scenario.round_weights[k:]
    label: Any = scenario.weights if k == 0 else tuple(float(w) for w in weights)
    future = Scenario(drones=tuple(drones), targets=future_targets, rounds=n_future,
                      weights=label, energy=scenario.energy,
                      recharge_s=scenario.recharge_s, name=scenario.name,
                      geo_origin=scenario.geo_origin, airspace=scenario.airspace,
                      wind=_future_wind(scenario, k), terrain=scenario.terrain)
    ends = (scenario.num_targets + scenario.num_drones + np.arange(scenario.num_drones)
            if scenario.has_landing else np.zeros(0, dtype=np.intp))
    nodes = np.concatenate([targets, scenario.num_targets + np.arange(scenario.num_drones),
                            ends]).astype(np.intp)
    future.__dict__["legs"] = scenario.legs.subset(nodes)  # no second leg computation
    return Future(scenario=future, targets=targets, fixed_rounds=k, history=tuple(kept))


def _future_wind(scenario: Scenario, k: int) -> Wind | None:
    """The forecast of rounds k+1..N (``by_round`` sliced)."""
    wind = scenario.wind
    if wind is None or wind.by_round is None or k == 0:
        return wind
    return Wind(nominal=wind.nominal, by_round=wind.by_round[k:])
