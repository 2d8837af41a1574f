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
never makes a flight longer (triangle inequality) or heavier. ``eps`` makes
energy a tie-breaker only. HiGHS (through scipy) solves it with a node limit,
so the result depends on the pool alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from earlybird.model.scenario import Scenario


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
                  node_limit: int = 2000, time_limit: float | None = None
                  ) -> list[list[list[int]]] | None:
        """The best plan made of pooled flights (module docstring), as tours per
        drone and round, or None when the solver found no plan."""
        from scipy.optimize import Bounds, LinearConstraint, milp
        from scipy.sparse import coo_matrix

        n, n_rounds = scenario.num_targets, self.n_rounds
        classes: dict[tuple[float, ...], list[int]] = {}
        for u in range(scenario.num_drones):
            key = (float(self.depot_of[u]), float(scenario.batteries[u]),
                   float(hover_cost[u]), float(distance_cost[u]),
                   *scenario.available[u, :n_rounds].tolist())
            classes.setdefault(key, []).append(u)
        members = list(classes.values())
        flights = sorted(self.flights.items(), key=lambda kv: (kv[0][0], sorted(kv[0][1])))
        col_flight, col_class, col_round, col_energy = [], [], [], []
        rounds = [k for k in range(n_rounds) if weights[k] > 0]
        release = scenario.release
        for f, ((depot, _), (dist, hover, visits)) in enumerate(flights):
            known_from = int(release[visits].max()) - 1 if len(visits) else 0
            for c, drones in enumerate(members):
                u = drones[0]
                energy = hover_cost[u] * hover + distance_cost[u] * dist
                if self.depot_of[u] != depot or energy > scenario.batteries[u]:
                    continue
                for k in rounds:
                    if k < known_from or not scenario.available[u, k]:
                        continue  # a mission in progress: not yet known, or not flying
                    col_flight.append(f)
                    col_class.append(c)
                    col_round.append(k)
                    col_energy.append(energy)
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
        options: dict[str, Any] = {"node_limit": int(node_limit), "presolve": True}
        if time_limit is not None:
            options["time_limit"] = max(float(time_limit), 0.01)
        res = milp(-cost, integrality=np.concatenate([np.ones(m), np.zeros(n_y)]),
                   bounds=Bounds(0, 1), constraints=LinearConstraint(matrix, -np.inf, upper),
                   options=options)
        if res.x is None:
            return None
        chosen = sorted((int(c) for c in np.flatnonzero(res.x[:m] > 0.5)),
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
