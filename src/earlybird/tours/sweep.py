"""A sweep start: each drone's sector flown in lanes, cut into flights by battery.

What a survey tool flies over a search area, as a start for the ``ils``
search on large maps: the sweep algorithm's sectors (Gillett and Miller,
"A heuristic algorithm for the vehicle-dispatch problem", Operations
Research 22(2), 1974) and boustrophedon lanes within each.

- Each target goes to the drone whose depot is nearest (straight lines);
  drones sharing a depot split its targets by bearing, in equal shares.
- A drone's targets are read in lanes: rows of width ``lane``, nearest the
  depot first, alternating direction. The lanes run along the direction of
  the points' nearest neighbours (folded by 60 degrees: an area's points
  lie on a triangular lattice, whose rows run along any of its three
  neighbour directions) most across the way from the depot to the sector,
  so that each lane lies farther out than the one before. ``lane`` is
  sqrt(3)/2 times the median distance to the nearest point: the lattice's
  row spacing.
- Round after round, the drone's flight takes the next targets of its
  lanes (released by then) while it still fits the battery under every
  member of the round's forecast (the exact test, leg energies summed per
  member); a target whose leg there or back no member allows (an airspeed
  above the drone's limit) is passed over.

No approximation ratio; a start the search improves on.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from earlybird.model.scenario import Scenario
from earlybird.tours.neighbours import nearest_neighbours


def sweep_tours(scenario: Scenario) -> list[list[list[int]]]:
    """``tours[u][k]``: drone u's flight in round k + 1 (module docstring)."""
    n = scenario.num_targets
    tours: list[list[list[int]]] = [[[] for _ in range(scenario.rounds)]
                                    for _ in range(scenario.num_drones)]
    if n == 0 or scenario.num_drones == 0:
        return tours
    xy = scenario.target_xy
    reachable = scenario.reachable
    base, lane = _lattice(scenario)
    for u, mine in enumerate(_sectors(scenario)):
        mine = mine[reachable[u, mine]]
        if len(mine):
            depot = scenario.depot_xy[u]
            axis = _axis(base, depot, xy[mine])
            _cut(scenario, u, _boustrophedon(xy[mine], depot, axis, lane, mine), tours[u])
    return tours


def _sectors(scenario: Scenario) -> list[NDArray[np.intp]]:
    """Each drone's targets: the nearest depot's, split by bearing among its drones."""
    xy, depots = scenario.target_xy, scenario.depot_xy
    sites, site_of = np.unique(depots, axis=0, return_inverse=True)
    site_of = site_of.ravel()
    nearest = np.empty(len(xy), dtype=np.intp)
    best = np.full(len(xy), np.inf)
    for s, point in enumerate(sites):
        d = np.hypot(xy[:, 0] - point[0], xy[:, 1] - point[1])
        closer = d < best
        best[closer], nearest[closer] = d[closer], s
    out: list[NDArray[np.intp]] = [np.zeros(0, dtype=np.intp)] * scenario.num_drones
    for s, point in enumerate(sites):
        drones = np.flatnonzero(site_of == s)
        targets = np.flatnonzero(nearest == s)
        bearing = np.arctan2(xy[targets, 1] - point[1], xy[targets, 0] - point[0])
        targets = targets[np.argsort(bearing, kind="stable")]
        for j, u in enumerate(drones):
            out[u] = targets[j * len(targets) // len(drones):(j + 1) * len(targets) // len(drones)]
    return out


def _lattice(scenario: Scenario) -> tuple[float, float]:
    """(the points' neighbour direction folded into [0, 60) degrees, in
    radians; the lane width): module docstring."""
    xy = scenario.target_xy
    if len(xy) < 2:
        return 0.0, 1.0
    dist, idx = nearest_neighbours(xy, 2)
    step = xy[idx[:, 1]] - xy
    lane = float(np.sqrt(3) / 2 * np.median(dist[:, 1])) or 1.0
    spread = (np.arctan2(step[:, 1], step[:, 0]) % (np.pi / 3)) * 6  # the fold, unrolled
    base = float(np.arctan2(np.sin(spread).mean(), np.cos(spread).mean()) / 6) % (np.pi / 3)
    return base, lane


def _axis(base: float, depot: NDArray[np.float64], points: NDArray[np.float64]
          ) -> NDArray[np.float64]:
    """The lattice direction most across the way from the depot to the
    sector's centre: each lane then lies farther out than the one before."""
    out = points.mean(axis=0) - depot
    want = float(np.arctan2(out[1], out[0])) + np.pi / 2 if np.hypot(*out) > 0 else 0.0
    choices = base + np.arange(3) * np.pi / 3
    gap = np.abs((choices - want + np.pi / 2) % np.pi - np.pi / 2)
    theta = float(choices[int(np.argmin(gap))])
    return np.array([np.cos(theta), np.sin(theta)])


def _boustrophedon(points: NDArray[np.float64], depot: NDArray[np.float64],
                   axis: NDArray[np.float64], lane: float, ids: NDArray[np.intp]
                   ) -> NDArray[np.intp]:
    """``ids`` in lanes along ``axis``, nearest the depot first, alternating."""
    across = np.array([-axis[1], axis[0]])
    along, side = points @ axis, points @ across
    row = np.round((side - side.min()) / lane).astype(np.int64)
    depot_row = (float(depot @ across) - side.min()) / lane
    rows = np.unique(row)
    rows = rows[np.argsort(np.abs(rows - depot_row), kind="stable")]
    parts = []
    for j, r in enumerate(rows):
        here = np.flatnonzero(row == r)
        here = here[np.argsort(along[here], kind="stable")]
        parts.append(here[::-1] if j % 2 else here)
    return ids[np.concatenate(parts)]


def _cut(scenario: Scenario, u: int, order: NDArray[np.intp], rounds: list[list[int]]) -> None:
    """Fill drone u's flights (``rounds``) from ``order``, round by round, each
    while it fits the battery under every member (in still air: the energy
    model on the flight's metres and hovers)."""
    battery = scenario.drones[u].battery
    taken = np.zeros(len(order), dtype=bool)
    for k in range(scenario.rounds):
        if not scenario.available[u, k] or scenario.round_weights[k] <= 0 or taken.all():
            continue
        todo = np.flatnonzero(~taken & (scenario.release[order] <= k + 1))
        if not len(todo):
            continue
        chosen = _one_flight(scenario, u, k, order[todo], battery)
        taken[todo[chosen]] = True
        rounds[k] = [int(i) for i in order[todo[chosen]]]


def _one_flight(scenario: Scenario, u: int, k: int, order: NDArray[np.intp],
                battery: float) -> NDArray[np.intp]:
    """Positions of ``order`` drone u flies in round k + 1: greedily, the next
    target while the flight (through those taken, back to the depot or on to
    its landing point) fits."""
    depot, end = scenario.depot_node(u), scenario.end_node(u)
    costs = scenario.wind_costs if scenario.windy else None
    key = int(costs.keys[u, k]) if costs is not None else 0
    chosen: list[int] = []
    last, spent = depot, None  # spent: (J,) energies so far under each member
    hover = 0.0
    drone = scenario.drones[u]
    block = 256
    p = 0
    while p < len(order):
        nxt = order[p:p + block]
        prev = np.concatenate(([last], nxt[:-1]))
        if costs is not None:
            legs = costs.member_energy(key, prev, nxt)  # (J, b)
            back = costs.member_energy(key, nxt, np.full(len(nxt), end))
            rates = costs.hover_rates(key)[:, None]
        else:
            legs = scenario.legs.between(prev, nxt)[None]
            back = scenario.legs.between(nxt, np.full(len(nxt), end))[None]
            rates = None
        hovers = hover + np.cumsum(scenario.hover_s[nxt])
        base = np.zeros((len(legs), 1)) if spent is None else spent[:, None]
        run = base + np.cumsum(legs, axis=1)  # each member's legs up to each target
        if rates is not None:
            total = (run + back + rates * hovers[None]).max(axis=0)
        else:
            total = scenario.energy.tour_energy(run[0] + back[0], hovers, drone)
        over = np.flatnonzero(~(total <= battery))
        stop = int(over[0]) if len(over) else len(nxt)
        chosen.extend(range(p, p + stop))
        if stop > 0:
            last, spent, hover = int(nxt[stop - 1]), run[:, stop - 1], float(hovers[stop - 1])
        if stop == len(nxt):
            p += stop
            continue
        if np.isfinite(total[stop]):
            break  # the battery is full
        p += stop + 1  # a leg no member allows (an airspeed limit): passed over
    return np.asarray(chosen, dtype=np.intp)
