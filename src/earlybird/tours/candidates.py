"""Candidate tours (paper Sec. V-B): contiguous pieces of one order per drone.

For each drone u a visiting order s = <v_1, ..., v_m> over the targets is
computed (:func:`drone_orders`), and the candidates are the subtours
<d_u, v_i, ..., v_j, d_u> whose energy fits the battery b_u. They are kept as
arrays: a start and an end position on the drone's order (inclusive), with
the energy, length and hover time of each.

Only inclusion-maximal windows are kept (:func:`maximal_subtours`). This
loses nothing for weighted coverage: if a plan flies window p in some round
and p is contained in a feasible window p' of the same drone, flying p'
instead lowers (or keeps) the first inspection round tau_i of every target,
and since w is non-increasing, W(N) = sum_i value_i w(tau_i) cannot
decrease. So the optimum over the maximal windows equals the optimum over
all windows (Problem 2 keeps its value), and the greedy argmax of
Algorithm 1 (line 4) is always attained by a maximal window: a superset
never has a smaller marginal gain. Feasibility is monotone along an order
because energy models are non-decreasing in metres and hover seconds and
shortcutting never lengthens a Euclidean tour, so window [i, j] fits when
[i, j + 1] does; each start i therefore has one longest window, found by
a vectorised bisection over all starts at once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.model.distances import finite_lengths
from earlybird.model.scenario import Scenario
from earlybird.stopping import Budget
from earlybird.tours.tsp import cyclic_tour

ORDER_METHODS = ("2opt", "christofides", "christofides-per-drone")


def drone_orders(scenario: Scenario, method: str = "2opt",
                 budget: Budget | None = None) -> list[NDArray[np.intp]]:
    """One visiting order over all targets for each drone.

    ``"2opt"`` and ``"christofides"`` build a single cyclic tour (over the
    targets, resp. the targets and all depots) and read it, for each drone,
    from its own depot: the cycle is cut at the edge where inserting the depot
    costs least (resp. at the depot, other depots shortcut).
    ``"christofides-per-drone"`` is the paper to the letter: one Christofides
    tour over Psi and d_u for each drone (|U| times slower). ``budget`` cuts
    the 2-opt improvement short when exhausted (the orders stay valid).
    """
    if method not in ORDER_METHODS:
        raise ValueError(
            f"unknown order method {method!r} (known: {', '.join(ORDER_METHODS)})"
        )
    xy, depots = scenario.target_xy, scenario.depot_xy
    n = scenario.num_targets
    targets = np.arange(n)
    if method == "christofides-per-drone":
        orders = []
        for u in range(scenario.num_drones):
            stops = np.append(targets, scenario.depot_node(u))
            cycle = cyclic_tour(np.vstack([xy, depots[u : u + 1]]), "christofides",
                                matrix=_tsp_matrix(scenario, stops))
            orders.append(_read_from(cycle, n))
        return _reachable_only(scenario, orders)
    if method == "christofides":
        stops = np.arange(n + scenario.num_drones)  # targets, then depots: the nodes
        cycle = cyclic_tour(np.vstack([xy, depots]), "christofides",
                            matrix=_tsp_matrix(scenario, stops))
        orders = []
        for u in range(scenario.num_drones):
            order = _read_from(cycle, n + u)
            orders.append(order[order < n])
        return _reachable_only(scenario, orders)
    if scenario.legs.directed:  # flights that end at a landing point
        return _reachable_only(scenario, _open_orders(scenario, budget))
    cycle = cyclic_tour(xy, "2opt", budget, matrix=_tsp_matrix(scenario, targets))
    nxt = np.roll(cycle, -1)
    edge = scenario.legs.between(cycle, nxt)
    orders = []
    for u in range(scenario.num_drones):
        out, back = scenario.depot_distance_m[u], scenario.return_distance_m[u]
        with np.errstate(invalid="ignore"):  # (a landing point: the flight ends there)
            insertion = back[cycle] + out[nxt] - edge
        insertion = np.where(np.isfinite(insertion), insertion, np.inf)
        cut = int(np.argmin(insertion))  # depot goes between cycle[cut] and cycle[cut+1]
        orders.append(np.roll(cycle, -(cut + 1)))
    return _reachable_only(scenario, orders)


def _open_orders(scenario: Scenario, budget: Budget | None) -> list[NDArray[np.intp]]:
    """Orders for flights from a depot to a landing point (a planning view's
    directed legs: into the depot node is into the landing point): per
    distinct (depot, landing) pair, a 2-opt cycle over the targets, the
    depot D and the landing point L with the leg D-L free, read from D away
    from L: a path from the depot through every target to the landing point
    (a cycle through the targets alone, cut at the depot, would fly out and
    back along the way to the landing point)."""
    n = scenario.num_targets
    targets = np.arange(n)
    out: list[NDArray[np.intp]] = []
    made: dict[tuple[object, ...], NDArray[np.intp]] = {}
    matrix = np.zeros((n + 2, n + 2))  # the targets' block once, D and L per drone
    matrix[:n, :n] = finite_lengths(scenario.legs.rows(targets, targets), n + 2)
    far = float(matrix.max(initial=1.0)) * 4.0 * (n + 2)  # (no path: never worth a leg)
    for u in range(scenario.num_drones):
        d = scenario.depot_node(u)
        away, back = scenario.depot_distance_m[u], scenario.return_distance_m[u]
        key = (*scenario.legs.points[d], away.tobytes(), back.tobytes())
        if key not in made:
            matrix[:n, n] = matrix[n, :n] = np.where(np.isfinite(away), away, far)  # D
            matrix[:n, n + 1] = matrix[n + 1, :n] = np.where(np.isfinite(back), back, far)
            xy = np.vstack([scenario.target_xy, scenario.legs.points[[d, d]]])
            cycle = cyclic_tour(xy, "2opt", budget, matrix=matrix)  # (L, D-L free)
            at = int(np.flatnonzero(cycle == n)[0])
            if cycle[(at - 1) % (n + 2)] != n + 1:  # L after D: read the other way
                cycle = cycle[::-1]
                at = n + 1 - at
            order = np.concatenate([cycle[at + 1:], cycle[:at]])
            made[key] = order[order < n]
        out.append(made[key])
    return out


def _reachable_only(scenario: Scenario, orders: list[NDArray[np.intp]]
                    ) -> list[NDArray[np.intp]]:
    """Restricted airspace: each order without the targets no path joins to
    its drone's depot (inside a zone, or cut off). Any two targets left are
    joined (through the depot at worst), so every leg along the order is finite.
    In wind, each order is also flown in its cheaper direction."""
    if scenario.legs.restricted:
        orders = [order[np.isfinite(scenario.depot_distance_m[u][order])]
                  for u, order in enumerate(orders)]
    if scenario.windy:
        orders = [_cheaper_direction(scenario, u, order) for u, order in enumerate(orders)]
    return orders


def _cheaper_direction(scenario: Scenario, drone: int, order: NDArray[np.intp]
                       ) -> NDArray[np.intp]:
    """``order`` or its reverse, whichever closed tour from the drone's depot
    costs less energy in its wind (directed legs: :meth:`WindCosts.drone_matrix`)."""
    if len(order) < 2:
        return order
    costs = scenario.wind_costs
    cycle = np.concatenate(([scenario.depot_node(drone)], order, [scenario.depot_node(drone)]))
    with np.errstate(invalid="ignore"):
        m = costs.drone_worst_energy(drone, cycle[:-1], cycle[1:])
        ahead = float(np.nansum(np.where(np.isfinite(m), m, 0)))
        m = costs.drone_worst_energy(drone, cycle[1:], cycle[:-1])
        back = float(np.nansum(np.where(np.isfinite(m), m, 0)))
    return order[::-1].copy() if back < ahead else order


def _tsp_matrix(scenario: Scenario, stops: NDArray[np.intp]) -> NDArray[np.float64] | None:
    """Leg lengths among ``stops`` for the TSP when they are not straight lines
    (None: straight). Pairs no path joins get a length longer than any tour
    (their targets are unreachable anyway). On a large map around zones
    (:class:`~earlybird.model.distances.CornerLegs`: no (S, S) matrix) the
    order is a tour in straight lines; its legs bend when flown."""
    if not scenario.legs.restricted or scenario.legs.large:
        return None
    return finite_lengths(scenario.legs.rows(stops, stops), len(stops))


def _read_from(cycle: NDArray[np.intp], start: int) -> NDArray[np.intp]:
    at = int(np.flatnonzero(cycle == start)[0])
    return np.concatenate([cycle[at + 1 :], cycle[:at]])


@dataclass(frozen=True)
class DroneCandidates:
    """The candidate windows of one drone on its order (arrays of equal length).

    With ``cyclic`` orders a window may run past the end of the order and
    continue from its start: positions then index the order repeated twice
    (``end < start + len(order)``).
    """

    order: NDArray[np.intp]
    start: NDArray[np.intp]
    end: NDArray[np.intp]
    """Inclusive end position: the window visits positions start .. end."""
    distance_m: NDArray[np.float64]
    hover_s: NDArray[np.float64]
    energy: NDArray[np.float64]
    cyclic: bool = False
    rounds: NDArray[np.bool_] | None = None
    """(len, N): the rounds each window fits its battery in (by-round wind,
    each window priced in each round's forecast); None: every round."""

    def __len__(self) -> int:
        return len(self.start)

    def fits(self, round_index: int) -> NDArray[np.bool_]:
        """Which windows fit the battery in round ``round_index + 1``."""
        if self.rounds is None:
            return np.ones(len(self), dtype=bool)
        return self.rounds[:, round_index]

    def targets(self, c: int) -> NDArray[np.intp]:
        """Target indices of candidate ``c`` in visiting order."""
        return np.take(self.order, np.arange(self.start[c], self.end[c] + 1), mode="wrap")

    @property
    def positions(self) -> NDArray[np.intp]:
        """The order as windows index it: repeated twice when cyclic."""
        return np.concatenate([self.order, self.order]) if self.cyclic else self.order


@dataclass(frozen=True)
class CandidateSet:
    """Candidates for all drones."""

    per_drone: tuple[DroneCandidates, ...]

    @property
    def size(self) -> int:
        return sum(len(c) for c in self.per_drone)

    def covered(self, num_targets: int) -> NDArray[np.bool_]:
        """Which targets some window visits."""
        out = np.zeros(num_targets, dtype=bool)
        for c in self.per_drone:
            positions = c.positions
            if not len(c) or not len(positions):
                continue
            steps = np.zeros(len(positions) + 1, dtype=np.intp)
            np.add.at(steps, c.start, 1)
            np.add.at(steps, c.end + 1, -1)
            out[positions[np.cumsum(steps[:-1]) > 0]] = True
        return out


def window_stats(
    scenario: Scenario, drone: int, positions: NDArray[np.intp],
    start: NDArray[np.intp], end: NDArray[np.intp],
    prefix: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Metres flown and seconds hovered by the windows [start, end] of ``positions``.

    ``prefix``: :func:`window_prefix` of ``positions``, when the caller asks
    for many windows of the same order.
    """
    along, hover = prefix if prefix is not None else window_prefix(scenario, positions)
    out = scenario.depot_distance_m[drone][positions]
    back = scenario.return_distance_m[drone][positions]  # (to its landing point)
    distance = out[start] + along[end] - along[start] + back[end]
    return distance, hover[end + 1] - hover[start]


def window_prefix(scenario: Scenario, positions: NDArray[np.intp]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Prefix sums along ``positions``: metres from position 0 to k, and hovers."""
    legs = scenario.legs.along(positions)
    along = np.concatenate(([0.0], np.cumsum(legs)))  # along[k]: from position 0 to k
    hover = np.concatenate(([0.0], np.cumsum(scenario.hover_s[positions])))
    return along, hover


def window_energy(
    scenario: Scenario, drone: int, positions: NDArray[np.intp],
    start: NDArray[np.intp], end: NDArray[np.intp],
    prefix: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    wind_prefix: NDArray[np.float64] | None = None,
    key: int | None = None,
) -> NDArray[np.float64]:
    """Energy of the windows [start, end] of ``positions`` flown in that order.

    In wind (:attr:`Scenario.windy`) each directed leg costs its energy at
    the worst member of the forecast class ``key`` (:meth:`WindCosts.worst_energy`;
    None: of the worst round the drone may fly, :meth:`WindCosts.drone_worst_energy`):
    a window that fits then fits under every member of those rounds.
    ``wind_prefix``: :func:`wind_window_prefix` of ``positions`` (same ``key``).
    """
    distance, hover = window_stats(scenario, drone, positions, start, end, prefix)
    if not scenario.windy:
        return scenario.energy.tour_energy(distance, hover, scenario.drones[drone])
    _, rate = _wind_pricing(scenario, drone, key)
    along, blocked, out, back = wind_prefix if wind_prefix is not None else wind_window_prefix(
        scenario, drone, positions, key)
    inside = np.where(blocked[end] > blocked[start], np.inf, along[end] - along[start])
    legs = out[start] + inside + back[end]
    return rate * hover + legs


def _wind_pricing(scenario: Scenario, drone: int, key: int | None
                  ) -> tuple[Callable[[Any, Any], NDArray[np.float64]], float]:
    """(the energies of legs a -> b, the hover rate) a window of ``drone`` is
    priced with in wind."""
    costs = scenario.wind_costs
    if key is None:
        return partial(costs.drone_worst_energy, drone), costs.drone_hover_rate(drone)
    return partial(costs.worst_energy, key), costs.hover_rate(key)


def wind_window_prefix(scenario: Scenario, drone: int, positions: NDArray[np.intp],
                       key: int | None = None, cyclic: bool = False) -> NDArray[np.float64]:
    """(4, m) along the m ``positions`` (wind): prefix sums of the flyable legs'
    directed energies and of the legs that cannot be flown (an airspeed
    above the drone's limit), so that such a leg blocks only the windows
    that contain it (an inf in one sum would poison every later difference);
    then the energies of the legs from the depot to each position and back
    (each leg computed once: a bisection over the windows asks for them
    again and again). ``cyclic``: ``positions`` are an order twice (its
    depot legs are computed once)."""
    energy, _ = _wind_pricing(scenario, drone, key)
    legs = energy(positions[:-1], positions[1:])
    bad = ~np.isfinite(legs)
    depot = scenario.depot_node(drone)
    once = positions[:len(positions) // 2] if cyclic else positions
    out, back = energy(depot, once), energy(once, depot)
    if cyclic:  # the positions are the order twice
        out, back = np.tile(out, 2), np.tile(back, 2)
    return np.vstack([np.concatenate(([0.0], np.cumsum(np.where(bad, 0.0, legs)))),
                      np.concatenate(([0.0], np.cumsum(bad))),
                      out, back])


def longest_windows(scenario: Scenario, drone: int, order: NDArray[np.intp],
                    cyclic: bool = False, key: int | None = None) -> NDArray[np.intp]:
    """For each start i, the last end j with window [i, j] within battery (i-1: none),
    in wind priced in forecast class ``key`` (:func:`window_energy`).

    Bisection over all starts at once: O(m log m) energy evaluations.
    """
    m = len(order)
    positions = np.concatenate([order, order]) if cyclic else order
    prefix = window_prefix(scenario, positions)
    wind = (wind_window_prefix(scenario, drone, positions, key, cyclic) if scenario.windy
            else None)
    spec = scenario.drones[drone]
    starts = np.arange(m)
    lo = starts - 1  # largest end known feasible (i - 1: the empty window)
    hi = starts + m if cyclic else np.full(m, m)  # smallest end known infeasible
    while True:
        open_ = hi - lo > 1
        if not open_.any():
            return lo
        mid = (lo + hi) // 2
        idx = np.flatnonzero(open_)
        fits = window_energy(scenario, drone, positions, starts[idx], mid[idx], prefix,
                             wind, key) <= spec.battery
        lo[idx] = np.where(fits, mid[idx], lo[idx])
        hi[idx] = np.where(fits, hi[idx], mid[idx])


def maximal_subtours(scenario: Scenario, drone: int, order: NDArray[np.intp],
                     cyclic: bool = False) -> DroneCandidates:
    """The inclusion-maximal battery-feasible windows of ``order`` for ``drone``.

    A window [i, j*(i)] is maximal unless the window of start i-1 contains
    it, that is unless j*(i) <= j*(i-1) (cyclically, start 0 follows start
    m-1). Windows are sorted by start. When the drone's rounds have
    different forecasts (``wind.by_round``), the windows maximal in each
    round's forecast, each marked with the rounds it fits in
    (:attr:`DroneCandidates.rounds`): pricing every window at the worst
    round would give calm rounds the storm's short flights.
    """
    order = np.asarray(order, dtype=np.intp)
    m = len(order)
    if m == 0:  # nothing this drone can reach (restricted airspace cut it off)
        empty = np.zeros(0, dtype=np.intp)
        return DroneCandidates(order=order, start=empty, end=empty.copy(),
                               distance_m=np.zeros(0), hover_s=np.zeros(0),
                               energy=np.zeros(0), cyclic=cyclic)
    positions = np.concatenate([order, order]) if cyclic else order
    keys = scenario.wind_costs.drone_keys(drone) if scenario.windy else np.zeros(0, np.int64)
    if len(keys) <= 1:
        start, end = _maximal(scenario, drone, order, cyclic, None)
        distance, hover = window_stats(scenario, drone, positions, start, end)
        energy = window_energy(scenario, drone, positions, start, end)
        return DroneCandidates(order=order, start=start, end=end, distance_m=distance,
                               hover_s=hover, energy=energy, cyclic=cyclic)
    pairs = np.unique(np.concatenate([np.column_stack(_maximal(scenario, drone, order, cyclic,
                                                               int(k))) for k in keys]), axis=0)
    start, end = pairs[:, 0].copy(), pairs[:, 1].copy()
    distance, hover = window_stats(scenario, drone, positions, start, end)
    battery = scenario.drones[drone].battery
    energies = np.array([window_energy(scenario, drone, positions, start, end, key=int(k))
                         for k in keys])  # (K, windows)
    fits = energies <= battery
    column = {int(k): j for j, k in enumerate(keys)}
    rounds = np.zeros((len(start), scenario.rounds), dtype=bool)
    for n, k in enumerate(scenario.wind_costs.keys[drone]):
        if int(k) in column:  # a round the drone may fly in
            rounds[:, n] = fits[column[int(k)]]
    energy = np.where(fits, energies, np.inf).min(axis=0)
    return DroneCandidates(order=order, start=start, end=end, distance_m=distance,
                           hover_s=hover, energy=energy, cyclic=cyclic, rounds=rounds)


def _maximal(scenario: Scenario, drone: int, order: NDArray[np.intp], cyclic: bool,
             key: int | None) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(start, end) of the maximal windows of ``order`` priced in class ``key``."""
    m = len(order)
    last = longest_windows(scenario, drone, order, cyclic, key)
    starts = np.arange(m)
    if cyclic:
        previous = np.concatenate(([last[-1] - m], last[:-1]))
    else:
        previous = np.concatenate(([-1], last[:-1]))
    keep = (last >= starts) & (last > previous)
    full = last - starts + 1 >= m
    if full.any():  # the whole order fits: one window, not m rotations of it
        keep = starts == np.flatnonzero(full)[0]
        last = np.where(keep, starts + m - 1, last)
    return starts[keep], last[keep]


def candidate_tours(
    scenario: Scenario, order: str = "2opt", orders: list[NDArray[np.intp]] | None = None
) -> CandidateSet:
    """Inclusion-maximal contiguous subtours of each drone's order (Sec. V-B).

    ``"christofides-per-drone"`` keeps the paper's windows exactly: pieces of
    the order read from the depot, never across it. The shared-cycle orders
    (``"2opt"``, ``"christofides"``) take every piece of the cycle, also those
    across the point where the drone's order was cut: a superset of the
    linear windows of the same cycle, so never a worse optimum. ``orders``,
    when given, are the result of ``drone_orders(scenario, order)``.

    Parameters
    ----------
    scenario
        The drones, targets and energy model.
    order
        One of :data:`ORDER_METHODS`: ``2opt``, ``christofides`` or
        ``christofides-per-drone``.
    orders
        Each drone's order, computed already (optional).

    Returns
    -------
    CandidateSet
        Per drone, every maximal window within its battery (per round's
        wind where it blows).
    """
    if orders is None:
        orders = drone_orders(scenario, order)
    cyclic = order != "christofides-per-drone"
    return CandidateSet(tuple(
        maximal_subtours(scenario, u, orders[u], cyclic)
        for u in range(scenario.num_drones)
    ))
