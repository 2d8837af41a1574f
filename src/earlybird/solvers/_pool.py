"""A pool of the flights ``ils`` has flown, and their best recombination.

Why: independent restarts of the search end in different plans that often
share most flights and differ in one; the best plan may need a flight of
one restart beside the flights of another. Collecting every flight the
search holds and choosing the best compatible set by integer programming is
the set-partitioning step of matheuristics for vehicle routing
(Subramanian, Uchoa and Ochi, "A hybrid algorithm for a class of vehicle
routing problems", Computers & Operations Research 40(10), 2013).

Model (maximum coverage, one column per pooled flight f, drone class c and
round n): binary x[f,c,n] flies f with a drone of class c in round n; y[i,n]
in [0, 1] says target i counts in round n. Then

    max  sum w(n) v(i) y[i,n] - eps * sum energy(f,c) x[f,c,n]
    s.t. y[i,n] <= sum over flights f containing i of x[f,c,n]
         sum over n of y[i,n] <= 1
         sum over f of x[f,c,n] <= number of drones of class c

A drone class is the drones with the same depot and landing point, battery
and energy form, so identical drones are one class (no symmetric copies); a
flight is offered to every class with its ends whose battery it fits. Flights may overlap: a target
chosen twice is kept in its earliest flight and dropped from the others, which
never makes a flight longer (triangle inequality) or heavier. So a flight
whose targets lie inside another flight open to the same class and round is
never needed, and its columns are dropped before the solve (on the pools of
10-second TOP runs, a quarter to two fifths of them; the programme is then
solved to optimality 1.5 to 1.8 times sooner). ``eps`` makes energy a
tie-breaker only. HiGHS (highspy, one thread) solves it with a node limit,
from the search's best plan as its first incumbent: cut by a time limit, it
hands back that plan or better (with scipy's ``milp``, which takes no start,
10-second runs often got a plan hundreds of points below the search's).
"""

from __future__ import annotations

import numpy as np

from earlybird.model.scenario import Scenario

GRACE_S = 0.2
"""Seconds HiGHS may take to stop once asked: on maps of ``GRACE_TARGETS``
targets and more, the recombination asks it that long before its deadline
(on smaller ones that share of it)."""

GRACE_TARGETS = 2000


class FlightPool:
    """Distinct flights per depot: target set -> (metres, hover seconds, order),
    keeping the shortest order seen for each set."""

    def __init__(self, scenario: Scenario, n_rounds: int) -> None:
        self.n_rounds = n_rounds
        # a flight's metres depend on where it starts and where it ends (its depot
        # again, or a landing point): drones that share both share flights
        ends = [(*map(float, d), *map(float, e))
                for d, e in zip(scenario.depot_xy, scenario.landing_xy, strict=True)]
        self.depot_of = [ends.index(xy) for xy in ends]  # first drone with those ends
        self.flights: dict[tuple[int, frozenset[int]], tuple[float, float, np.ndarray]] = {}

    def copy(self) -> FlightPool:
        """A pool with the same flights (to recombine while searches add more)."""
        other = FlightPool.__new__(FlightPool)
        other.n_rounds, other.depot_of = self.n_rounds, self.depot_of
        other.flights = dict(self.flights)
        return other

    def add(self, nodes: np.ndarray, length: np.ndarray, rdist: np.ndarray,
            rhover: np.ndarray) -> None:
        """Add every non-empty flight of a search state (route r = u * N + n)."""
        for r in np.flatnonzero(length > 0):
            depot = self.depot_of[int(r) // self.n_rounds]
            route = nodes[r, : length[r]]
            key = (depot, frozenset(route.tolist()))
            old = self.flights.get(key)
            if old is None or rdist[r] < old[0] - 1e-9:
                self.flights[key] = (float(rdist[r]), float(rhover[r]), route.copy())

    def recombine(self, scenario: Scenario, values: np.ndarray, weights: np.ndarray,
                  hover_cost: np.ndarray, distance_cost: np.ndarray,
                  node_limit: int = 2000, time_limit: float | None = None,
                  start: list[list[list[int]]] | None = None, seed: int = 0
                  ) -> list[list[list[int]]] | None:
        """The best plan made of pooled flights (module docstring), as tours per
        drone and round, or None when the solver found no plan.

        ``start``, a plan of pooled flights (the search's best), is HiGHS's
        first incumbent: a time limit then never hands back less than it.
        """
        from scipy.sparse import coo_matrix

        from earlybird.engines.highs import import_highspy, new_highs, pass_model, run_until
        from earlybird.stopping import Budget

        budget = Budget(time_limit)  # (the model's making counts)

        n, n_rounds = scenario.num_targets, self.n_rounds
        classes: dict[tuple[float, ...], list[int]] = {}
        for u in range(scenario.num_drones):
            key = (float(self.depot_of[u]), float(scenario.batteries[u]),
                   float(hover_cost[u]), float(distance_cost[u]),
                   *scenario.available[u, :n_rounds].tolist())
            classes.setdefault(key, []).append(u)
        members = list(classes.values())
        class_of = {u: c for c, drones in enumerate(members) for u in drones}
        flights = sorted(self.flights.items(), key=lambda kv: (kv[0][0], sorted(kv[0][1])))
        index = {key: f for f, (key, _) in enumerate(flights)}
        rounds = [k for k in range(n_rounds) if weights[k] > 0]
        # the start's columns (flight, class, round), kept whatever dominates them
        started: list[tuple[int, int, int]] = []
        for u, drone_tours in enumerate(start or []):
            for k, flight in enumerate(drone_tours[:n_rounds]):
                f = index.get((self.depot_of[u], frozenset(flight)))
                if flight and f is not None and k in rounds:
                    started.append((f, class_of[u], k))
        depot_f = np.array([depot for (depot, _), _ in flights], dtype=np.int64)
        dist_f = np.array([dist for _, (dist, _, _) in flights])
        hover_f = np.array([hover for _, (_, hover, _) in flights])
        release = scenario.release  # a mission in progress: a flight is known from its targets'
        known_from = np.array([int(release[visits].max()) - 1 if len(visits) else 0
                               for _, (_, _, visits) in flights], dtype=np.int64)
        sets = [targets for (_, targets), _ in flights]
        undominated: dict[bytes, np.ndarray] = {}  # by the group's flights
        col_flight, col_class, col_round, col_energy = [], [], [], []
        for c, drones in enumerate(members):
            u = drones[0]
            energy_f = hover_cost[u] * hover_f + distance_cost[u] * dist_f
            fits = (depot_f == self.depot_of[u]) & (energy_f <= scenario.batteries[u])
            for k in rounds:
                if not scenario.available[u, k]:
                    continue
                group = np.flatnonzero(fits & (known_from <= k))
                group_key = group.tobytes()
                if group_key not in undominated:
                    undominated[group_key] = _undominated([sets[f] for f in group])
                kept = undominated[group_key].copy()
                mine = np.array([f for f, cc, kk in started if (cc, kk) == (c, k)], dtype=np.int64)
                kept[np.isin(group, mine)] = True
                chosen_f = group[kept]
                col_flight.extend(chosen_f.tolist())
                col_class.extend([c] * len(chosen_f))
                col_round.extend([k] * len(chosen_f))
                col_energy.extend(energy_f[chosen_f].tolist())
        m = len(col_flight)
        if m == 0:
            return None
        # variables: x (m columns), then y[i, k] for each target and active round
        n_active = len(rounds)
        n_y = n * n_active
        slot = {k: j for j, k in enumerate(rounds)}
        gain = (weights[rounds][None, :] * values[:, None]).ravel()  # y[i, k] at i * n_active + j
        energy = np.array(col_energy)
        positive = gain[gain > 0]
        eps = 1e-4 * positive.min() / max(energy.sum(), 1e-9) if len(positive) else 0.0
        cost = np.concatenate([-eps * energy, gain])
        # rows: coverage (y[i,k] - sum of x <= 0), each target once, drones per class and round
        col_slot = np.array([slot[k] for k in col_round], dtype=np.int64)
        sizes = np.array([len(flights[f][1][2]) for f in col_flight], dtype=np.int64)
        flown_targets = np.concatenate([flights[f][1][2] for f in col_flight]).astype(np.int64)
        rows = np.concatenate([flown_targets * n_active + np.repeat(col_slot, sizes),  # coverage
                               np.arange(n_y),
                               n_y + np.repeat(np.arange(n), n_active),  # once
                               n_y + n + np.array(col_class) * n_active + col_slot])  # drones
        cols = np.concatenate([np.repeat(np.arange(m), sizes), m + np.arange(n_y),
                               m + np.arange(n_y), np.arange(m)])
        vals = np.concatenate([-np.ones(sizes.sum()), np.ones(n_y + n_y + m)])
        n_rows = n_y + n + len(members) * n_active
        upper = np.concatenate([np.zeros(n_y), np.ones(n),
                                np.repeat([len(d) for d in members], n_active)])
        matrix = coo_matrix((vals, (rows, cols)), shape=(n_rows, m + n_y)).tocsr()
        h = new_highs(budget.left(), seed=seed)
        h.setOptionValue("mip_max_nodes", int(node_limit))
        # HiGHS's presolve took 0.97 s of a 0.96 s limit on a 2,061-column pool of
        # flights 40 targets long; without it such pools are solved 2-3 times sooner
        # (3 drones and more: a little slower to the optimum, the same when cut)
        h.setOptionValue("presolve", "off")
        integer = np.concatenate([np.ones(m, dtype=bool), np.zeros(n_y, dtype=bool)])
        pass_model(h, cost, np.zeros(m + n_y), np.ones(m + n_y), matrix,
                   np.full(n_rows, -np.inf), upper, integer)
        column = {key: j for j, key in enumerate(zip(col_flight, col_class, col_round,
                                                     strict=True))}
        started = [key for key in started if key in column]  # (a start beyond a battery)
        if started:
            x0 = np.zeros(m + n_y)
            for key in started:
                x0[column[key]] = 1.0
                f, _, k = key
                x0[m + flights[f][1][2] * n_active + slot[k]] = 1.0
            solution = import_highspy().HighsSolution()
            solution.col_value = x0
            h.setSolution(solution)
        # HiGHS looks at its clock and callbacks only now and then, the less
        # often the larger the map: on 5,000-20,000 targets it ran 0.25-0.4 s
        # past a deadline it was told of; on 100 it stops at once, and there
        # the recombination's last 0.2 s are worth having (results/top-own.md).
        # So it is asked to stop (through its callbacks) up to GRACE_S before
        # the deadline, by the map's size, and left a grace later.
        left = budget.left()
        early = GRACE_S * min(1.0, n / GRACE_TARGETS)
        outcome = run_until(h, Budget(None if left is None else max(0.0, left - early)),
                            grace_s=GRACE_S)
        candidates = [] if outcome.solution is None else [outcome.solution]
        if outcome.finished and h.getInfo().primal_solution_status != 0:
            candidates.append(np.asarray(h.getSolution().col_value))
        if not candidates:
            return None
        x = max(candidates, key=lambda v: float(cost @ v))  # (highspy 1.16: _handed_back_less)
        chosen = sorted((int(c) for c in np.flatnonzero(x[:m] > 0.5)),
                        key=lambda col: col_round[col])
        tours: list[list[list[int]]] = [[[] for _ in range(n_rounds)]
                                        for _ in range(scenario.num_drones)]
        flown: set[int] = set()
        for col in chosen:  # earliest round first: a target stays in its first flight
            k = col_round[col]
            u = next(v for v in members[col_class[col]] if not tours[v][k])
            route = [int(t) for t in flights[col_flight[col]][1][2] if int(t) not in flown]
            flown.update(route)
            tours[u][k] = route
        return tours


def _undominated(sets: list[frozenset[int]], work: float = 5e9) -> np.ndarray:
    """Which of the target ``sets`` are no strict subset of another: a flight
    inside another flight of the same drones is never needed (the larger one
    covers as much, and a target chosen twice is dropped from the later).

    Pairs are compared by one product of the sets' incidence matrix (over
    the targets they hold), in pieces of bounded memory; when that would
    take more than ``work`` multiply-adds (pools of long flights on large
    maps), every set is kept.
    """
    keep = np.ones(len(sets), dtype=bool)
    sizes = np.array([len(s) for s in sets], dtype=np.int64)
    if len(sets) < 2:
        return keep
    held = np.concatenate([np.fromiter(s, dtype=np.int64, count=len(s)) for s in sets])
    targets, columns = np.unique(held, return_inverse=True)
    if float(len(sets)) ** 2 * len(targets) > work:
        return keep
    incidence = np.zeros((len(sets), len(targets)), dtype=np.float32)  # (exact: counts < 2**24)
    incidence[np.repeat(np.arange(len(sets)), sizes), columns] = 1.0
    step = max(1, 4_000_000 // len(sets))  # rows at a time: 16 MB of products
    for first in range(0, len(sets), step):
        rows = slice(first, first + step)
        shared = incidence[rows] @ incidence.T
        inside = (shared == sizes[rows, None]) & (sizes[None, :] > sizes[rows, None])
        keep[rows] = ~inside.any(axis=1)
    return keep
