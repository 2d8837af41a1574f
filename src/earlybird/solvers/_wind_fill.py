"""In wind, the room the exact battery test leaves: filled after the search.

The ``ils`` kernels price every leg at its worst ensemble member and every
hover at the worst member over the drone's rounds (:func:`ils._kernel_legs`),
so the energy they plan with is a sum of per-leg maxima: at or above the exact
test's maximum over members of the per-member sums (:meth:`WindCosts.
flight_energy`). On paper-650 in a 6 m/s wind with two members the planned
energy of a flight is 8 % above the exact one on average, 16 % at most: that
much battery is left unused.

:func:`fill` spends it with the exact test. Round by round, from the first
(the heaviest weight), each drone's flight takes in turn the target that
gains most W(N) per unit of energy it adds at its cheapest position under
the worst member, among those inspected later or never (a later flight gives
it up), for as long as one fits every member's battery. Every move raises
W(N); the result is checked again by the caller (:func:`solver_result`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from earlybird.model.metrics import inspection_rounds
from earlybird.model.scenario import Scenario
from earlybird.model.wind_costs import WindCosts
from earlybird.stopping import Budget

CANDIDATES = 256
"""Targets priced per insertion: those nearest the flight (the rest cannot be cheap)."""

NEAREST = 32
"""On a large map, the targets nearest each stop the fill's sieve counts."""

SHORTLIST = 32
"""Of those, the best under the nominal wind priced under every member."""

MARGIN = 1e-9
"""Relative battery margin against round-off between this sum and the checker's."""


def fill(scenario: Scenario, tours: Sequence[Sequence[Sequence[int]]], n_rounds: int,
         budget: Budget | None = None) -> list[list[list[int]]]:
    """``tours`` (``tours[u][k]``: drone u's flight in round k+1, each fitting its
    battery under every member) with targets moved into earlier flights while
    the exact test allows; rounds from ``n_rounds`` on are left as they are."""
    costs = scenario.wind_costs
    out = [[list(f) for f in rounds] + [[] for _ in range(scenario.rounds - len(rounds))]
           for rounds in tours]
    weights = np.append(scenario.round_weights, 0.0)
    tau = inspection_rounds(scenario, out) - 1  # 0-based round, N when never
    owner = np.full(scenario.num_targets, -1, dtype=np.intp)
    for u, rounds in enumerate(out):
        for flight in rounds:
            owner[flight] = u
    open_ = np.ones(scenario.num_targets, dtype=bool)
    open_[scenario.unreachable_targets] = False
    points = scenario.target_xy
    near_of = _NearFlight(points, dense=costs.dense)
    for n in range(min(n_rounds, scenario.rounds)):
        if weights[n] <= 0:
            continue
        released = open_ & (scenario.release <= n + 1)
        for u in range(scenario.num_drones):
            if not scenario.available[u, n]:
                continue
            if budget is not None and budget.exhausted():
                return out
            # each target's squared distance to the flight's nearest stop, kept up
            # to date as targets go in (the candidates' first sieve)
            near = near_of.flight(np.vstack([scenario.depot_xy[u], points[out[u][n]]]))
            while budget is None or not budget.exhausted():
                target = _insert_one(scenario, costs, out, tau, owner, released, weights, u, n,
                                     near)
                if target < 0:
                    break
                near_of.add(near, points[target])
    return out


class _NearFlight:
    """Each target's squared distance to a flight's nearest stop (the fill's
    first sieve). On a small map exact, target by target; on a large one
    (wind legs computed when asked) only each stop's :data:`NEAREST` nearest
    targets are counted, from a k-d tree (the others stay at inf): O(stops
    log n) a flight and O(log n) a target added, not O(n) each."""

    def __init__(self, points: NDArray[np.float64], dense: bool) -> None:
        self.points = points
        self.tree = None
        if not dense and len(points) > NEAREST:
            from scipy.spatial import cKDTree

            self.tree = cKDTree(points)

    def flight(self, stops: NDArray[np.float64]) -> NDArray[np.float64]:
        near = np.full(len(self.points), np.inf)
        if self.tree is None:
            for xy in stops:
                np.minimum(near, ((self.points - xy) ** 2).sum(axis=1), out=near)
            return near
        dist, idx = self.tree.query(stops, k=NEAREST)
        np.minimum.at(near, idx.ravel(), dist.ravel() ** 2)
        return near

    def add(self, near: NDArray[np.float64], xy: NDArray[np.float64]) -> None:
        if self.tree is None:
            np.minimum(near, ((self.points - xy) ** 2).sum(axis=1), out=near)
            return
        dist, idx = self.tree.query(xy, k=NEAREST)
        np.minimum.at(near, idx, dist ** 2)


def _insert_one(scenario: Scenario, costs: WindCosts, out: list[list[list[int]]],
                tau: NDArray[np.intp], owner: NDArray[np.intp], released: NDArray[np.bool_],
                weights: NDArray[np.float64], u: int, n: int, near: NDArray[np.float64]
                ) -> int:
    """Move the best fitting target into drone u's flight of round n+1; its index,
    or -1 when none fits. ``near``: each target's squared distance to the flight."""
    key = int(costs.keys[u, n])
    hover_rates = costs.hover_rates(key)
    battery = scenario.drones[u].battery * (1 - MARGIN)
    flight = out[u][n]
    depot = scenario.depot_node(u)
    stops = np.array([depot, *flight, depot], dtype=np.intp)
    a, b = stops[:-1], stops[1:]
    energy = (costs.member_energy(key, a, b).sum(axis=1)
              + hover_rates * scenario.hover_s[flight].sum()) if flight else np.zeros(
                  len(hover_rates))
    cand = np.flatnonzero(released & (tau > n))
    if len(cand) == 0:
        return -1
    if len(cand) > CANDIDATES:  # the nearest to the flight's stops (straight lines)
        cand = cand[np.argpartition(near[cand], CANDIDATES)[:CANDIDATES]]
    gain = scenario.values[cand] * (weights[n] - weights[tau[cand]])
    # The nominal wind first, (P, C): a target that does not fit under it fits under
    # no member; the SHORTLIST best by W per energy go on to every member.
    added = (costs.member_energy(key, a[:, None], cand[None, :], 0)
             + costs.member_energy(key, cand[None, :], b[:, None], 0)
             - costs.member_energy(key, a, b, 0)[:, None]
             + hover_rates[0] * scenario.hover_s[cand][None, :])
    cheapest = np.where(energy[0] + added <= battery, added, np.inf).min(axis=0)
    score = np.where(np.isfinite(cheapest) & (gain > 0),
                     gain / np.maximum(cheapest, 1e-12), -np.inf)
    ranked = np.argsort(-score)[: int(np.isfinite(score).sum())]
    for lo in range(0, len(ranked), SHORTLIST):  # the next SHORTLIST when none fits
        chunk = ranked[lo: lo + SHORTLIST]
        target = _insert_best(scenario, costs, out, tau, owner, key, hover_rates, energy,
                              battery, a, b, cand[chunk], gain[chunk], u, n)
        if target >= 0:
            return target
    return -1


def _insert_best(scenario: Scenario, costs: WindCosts, out: list[list[list[int]]],
                 tau: NDArray[np.intp], owner: NDArray[np.intp], key: int,
                 hover_rates: NDArray[np.float64], energy: NDArray[np.float64], battery: float,
                 a: NDArray[np.intp], b: NDArray[np.intp], cand: NDArray[np.intp],
                 gain: NDArray[np.float64], u: int, n: int) -> int:
    """Of ``cand``, the target that gains most per energy under its worst member
    at its cheapest position, within every member's battery, moved in; -1 if none."""
    # (J, P, C): energy added by each candidate at each position, under each member
    added = (costs.member_energy(key, a[:, None], cand[None, :])
             + costs.member_energy(key, cand[None, :], b[:, None])
             - costs.member_energy(key, a, b)[:, :, None]
             + (hover_rates[:, None] * scenario.hover_s[cand][None, :])[:, None, :])
    fits = np.all(energy[:, None, None] + added <= battery, axis=0)
    worst = np.where(fits, added.max(axis=0), np.inf)
    position = worst.argmin(axis=0)
    price = worst[position, np.arange(len(cand))]
    score = np.where(np.isfinite(price) & (gain > 0), gain / np.maximum(price, 1e-12), -np.inf)
    flight = out[u][n]
    for j in np.argsort(-score):
        if not np.isfinite(score[j]):
            return -1
        target = int(cand[j])
        if tau[target] < scenario.rounds and not _fits_without(scenario, costs, out,
                                                                 int(owner[target]),
                                                                 int(tau[target]), target):
            continue  # giving it up would make the later flight heavier (no triangle
            # inequality: airspace with wind, a power curve that is not convex)
        if tau[target] < scenario.rounds:
            out[owner[target]][tau[target]].remove(target)
        flight.insert(int(position[j]), target)
        tau[target], owner[target] = n, u
        return target
    return -1


def _fits_without(scenario: Scenario, costs: WindCosts, out: list[list[list[int]]], u: int,
                  k: int, target: int) -> bool:
    rest = [i for i in out[u][k] if i != target]
    if not rest:
        return True
    energy = costs.flight_energy(u, k, rest)
    return bool(np.all(energy <= scenario.drones[u].battery * (1 - MARGIN)))
