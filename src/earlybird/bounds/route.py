"""A route-based upper bound on W(N): the LP over flights, by column generation.

The master LP (maximise), over drone classes c (drones with the same depot,
battery, energy coefficients and rounds available; m[c, n] of them fly in
round n), rounds n with w(n) > 0, and flights r of class c (columns)::

    max   sum_{i,n} w(n) v_i y[i,n]
    s.t.  y[i,n] - sum_{c, r ∋ i} x[c,n,r] <= 0        (dual pi[i,n] >= 0)
          sum_n y[i,n] <= 1                           (dual sigma[i] >= 0)
          sum_r x[c,n,r] <= m[c,n]                    (dual mu[c,n] >= 0)
          x, y >= 0;  y[i,n] absent before i's release round

Every plan is a 0/1 point of it (x: the flights flown, y: each target's
first round), so its optimum over *all* flights bounds W(N) of every plan.
The columns are generated: for duals (pi, sigma, mu) of the restricted LP,
a flight r of class c in round n has reduced cost sum_{i in r} pi[i,n] -
mu[c,n]. Validity at any moment (a Lagrangian, or Farley, bound): (pi,
sigma, mu') is feasible for the dual of the full LP when mu'[c,n] >= the
best flight's prize P*[c,n] = max_r sum_{i in r} pi[i,n] (the y columns
are all present, so pi + sigma >= w v already holds), hence

    W(N) <= sum_i sigma_i + sum_{c,n} m[c,n] max(mu[c,n], U[c,n])

for any U[c,n] with max(mu, U) >= P*[c,n]. U is the smaller of two:
the fractional knapsack of prizes against each target's share of any
flight (a hover plus half its two shortest legs, as in the all-tours
bound), and the ng-route labelling's answer (:mod:`earlybird.bounds._labelling`:
ng-routes contain every elementary flight; labels are pruned by that
knapsack on the energy left, and when the label cap cuts the labelling
short the best completion bound of the labels left stands in for the
flights not seen; with legs the same both ways it is bidirectional, two
half-battery labellings joined). Between exact labellings, columns come
from heuristics (improved known flights, a labelling that compares labels
without their memories); they give no U, so the bound is updated by the
exact pricing only. The bound reported is the smallest such value seen
(rounded down when W(N) is an integer); when no flight has a positive
reduced cost it equals the restricted LP. Proof and measurements:
``docs/optimisation.md``.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from earlybird.bounds.relaxation import calm_relaxation
from earlybird.model.energy import linear_form
from earlybird.model.scenario import Scenario
from earlybird.stopping import Budget, interrupted

_log = logging.getLogger(__name__)

LABELLING_LIMIT = 400
"""Beyond this many reachable targets the route bound prices by the knapsack
alone (the labelling is out of reach), which is never below the all-tours
bound; ``earlybird bound`` then runs the tour LP (:mod:`earlybird.bounds.tour_lp`)
instead."""

_MORE = 30
"""Extra columns a labelling returns (the best elementary flight ending at
each of that many targets)."""



@dataclass(frozen=True)
class RouteBound:
    """What :func:`route_bound` found: the bound, the last restricted LP and how
    the column generation ended.
    """

    value: float
    """The bound: never below W(N) of any plan."""
    lp_value: float
    """The last restricted LP's value (a bound only when ``proven``)."""
    proven: bool
    """No column with a positive reduced cost was left (exact ng pricing)."""
    iterations: int
    columns: int
    seconds: float
    stopped: str = "converged"
    """Why the generation ended: converged, time, interrupted (Ctrl-C),
    iterations, lp (the master LP failed) or stalled (only known columns
    priced out)."""


def _classes(scenario: Scenario, rounds: int) -> tuple[list[list[int]], np.ndarray]:
    a, b = linear_form(scenario)
    groups: dict[tuple, list[int]] = {}
    for u, drone in enumerate(scenario.drones):
        key = (tuple(drone.depot), drone.landing, float(drone.battery), float(a[u]),
               float(b[u]))
        groups.setdefault(key, []).append(u)
    classes = list(groups.values())
    m = np.array([[scenario.available[members, n].sum() for n in range(rounds)]
                  for members in classes], dtype=float)
    return classes, m


def route_bound(scenario: Scenario, *, time_limit: float | None = 30.0,
                plans: tuple = (), max_iterations: int = 500,
                max_labels: int = 300_000, ng_limit: int = LABELLING_LIMIT,
                smoothing: float = 0.5, heuristic_seeds: int = 5,
                progress: Any = None, ng_sizes: tuple[int, ...] = (8, 16, 24),
                bidirectional: bool = True, heuristic_streak: int = 10,
                ng_fallback: int | None = 4, central_duals: bool = True) -> RouteBound:
    """The column-generation bound of the module docstring.

    ``plans``: tours (``tours[u][k]``) whose flights start the column pool.
    Pricing by ng-route labelling when at most ``ng_limit`` targets are
    reachable (else the knapsack bound prices alone, and the bound is then
    never below the all-tours bound: use :mod:`earlybird.bounds.tour_lp`
    there), at duals smoothed
    towards those of the best bound so far by ``smoothing`` (Wentges; 0: the
    LP's duals). Before each labelling, the ``heuristic_seeds`` columns of
    best reduced cost are improved by dropping and inserting targets
    (:func:`_improve`), which gives columns fast and the labelling a prize
    to beat. ``progress(iteration, bound, seconds)`` is called after each
    iteration. When every w(n) v_i is an integer, so is W(N): the bound is
    rounded down.

    ``central_duals``: the master by HiGHS's interior point method without
    crossover, whose duals are central in the optimal dual face (a vertex's,
    from the simplex, otherwise): far better prices when the master is
    degenerate, as it is once a plan's flights are in it (p7.2.s, 50 s:
    1167 against 1361). They are dual feasible only to a tolerance; the
    Lagrangian bound counts what each y gains beyond its duals, so it is
    valid at any duals.

    ``ng_sizes``: the ng-neighbourhood sizes, in turn. When the master
    converges on columns that revisit a target, the next size takes over
    (those columns leave, the bound so far stays): a tighter LP, at a
    dearer pricing.
    """
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix


    scenario = calm_relaxation(scenario)  # wind: a relaxation, valid (its docstring)

    from earlybird.bounds._labelling import best_ng_route, ng_neighbourhoods
    from earlybird.bounds.all_tours import end_metres, target_shares
    from earlybird.engines.numba_cache import compiled

    if not compiled(best_ng_route):
        import sys

        print("earlybird: compiling the route-bound kernels (once after installation or an "
              "upgrade, a few seconds)", file=sys.stderr, flush=True)

    started = time.perf_counter()
    budget = Budget(time_limit)  # the time limit and Ctrl-C (earlybird.stopping)
    rounds = scenario.effective_rounds
    weights = scenario.round_weights[:rounds]
    if rounds == 0:
        return RouteBound(0.0, 0.0, True, 0, 0, 0.0)
    a, b = linear_form(scenario)
    classes, m = _classes(scenario, rounds)
    reach = np.flatnonzero(scenario.reachable.any(axis=0))
    n = len(reach)
    if n == 0:
        return RouteBound(0.0, 0.0, True, 0, 0, time.perf_counter() - started)
    local = {int(t): j for j, t in enumerate(reach)}
    values = scenario.values[reach]
    release = scenario.release[reach]
    shares = target_shares(scenario)[:, reach]  # (landing points: module docstring)
    fixed = end_metres(scenario)
    # per class: leg lengths over the reachable targets and its depot (last);
    # a leg into the depot is the leg into its landing point, if it has one
    data = []
    for members in classes:
        u = members[0]
        nodes = np.append(reach, scenario.depot_node(u))
        dist = np.array(scenario.legs.rows(nodes, nodes), dtype=float)
        dist[:n, n] = scenario.return_distance_m[u, reach]
        dist[n, n] = 0.0  # the empty flight (the labelling never flies it)
        dist[~np.isfinite(dist)] = 1e30
        hover = np.ascontiguousarray(a[u] * scenario.hover_s[reach], dtype=float)
        ok = scenario.reachable[u, reach]
        ng_nodes, ng_pos = ng_neighbourhoods(dist[:n, :n], ng_sizes[0])
        cap = scenario.batteries[u] - b[u] * float(fixed[u])
        cost = hover + b[u] * shares[u]
        # bidirectional labelling (half the battery each way) needs legs
        # between targets of the same length both ways, and target sets in
        # two 64-bit words; an open flight's backward labels start at its
        # landing point (``_labelling``: "Open flights")
        open_end = not np.array_equal(dist[n, :n], dist[:n, n])
        half = (float(scenario.batteries[u]) / 2 if bidirectional and n <= 128
                and np.array_equal(dist[:n, :n], dist[:n, :n].T) else np.inf)
        data.append([u, dist, hover, ok, ng_nodes, ng_pos, cap, cost,
                     np.ascontiguousarray(cost * (1 - 1e-9), dtype=float), half, open_end])
    phase = 0  # index into ng_sizes
    # a labelling cut short (flights too long to label at this size) makes
    # the generation go on at ng_fallback, then grow again: a complete
    # labelling over a larger set of routes bounds better than a frontier
    cut_short = [False]
    fell_back = ng_fallback is None or ng_fallback >= ng_sizes[0]
    # the column pool per class: flights as (target, visits) pairs (an ng-route
    # may visit a target twice; it then counts twice in the coverage rows)
    columns: list[tuple[int, tuple[tuple[int, int], ...]]] = []
    seen: set[tuple[int, tuple[tuple[int, int], ...]]] = set()

    orders: list[list[int]] = []  # each column's flight, in order

    def add(c: int, route: Any) -> bool:
        route = [int(t) for t in route if int(t) >= 0]
        visits = tuple(sorted(Counter(route).items()))
        if not visits or (c, visits) in seen:
            return False
        seen.add((c, visits))
        columns.append((c, visits))
        orders.append(route)
        return True

    for c, entry in enumerate(data):
        for t in np.flatnonzero(entry[3]):  # every target the class reaches, alone
            add(c, [int(t)])
    class_of = {u: c for c, members in enumerate(classes) for u in members}
    for tours in plans:
        for u, flights in enumerate(tours):
            for flight in flights:
                add(class_of[u], [local[int(t)] for t in flight if int(t) in local])
    y_ok = (np.arange(1, rounds + 1)[:, None] >= release[None, :])  # (rounds, n)
    y_index = np.full((rounds, n), -1)
    y_index[y_ok] = np.arange(int(y_ok.sum()))
    n_y = int(y_ok.sum())
    y_gain = (weights[:, None] * values[None, :])[y_ok]  # w(n) v_i per y (row-major)
    y_target = np.nonzero(y_ok)[1]
    best_bound = float(values.sum() * weights[0])  # everything in round 1
    centre: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    # a labelling stops at the time limit, cut short (a valid, weaker bound)
    deadline = np.inf if budget.deadline is None else budget.deadline
    pace: list[float | None] = [None, None]  # labels per second of the last labelling
    # (exact, relaxed)

    def _label_cap(which: int) -> int:
        """A label cap that the time left allows at the last labelling's pace
        (``which``: 0 exact, 1 relaxed): the time limit holds within a call."""
        left, rate = budget.left(), pace[which]
        if left is None or rate is None:
            return max_labels
        return int(min(max_labels, max(2_000, rate * left)))

    def _price(pi: np.ndarray, sigma: np.ndarray, mu: np.ndarray, lp_pi: np.ndarray,
               lp_mu: np.ndarray, exact: bool = True) -> tuple[float, bool, bool]:
        """The Lagrangian bound at duals (pi, sigma, mu); whether a column of
        positive reduced cost at the LP's duals was added; whether no ng-route
        prices out at (pi, mu) (then the bound is the LP over ng-routes)."""
        # L(pi, sigma, mu): sum sigma, what y gains beyond its duals (0 at
        # dual-feasible duals; interior-point ones are so only to a
        # tolerance), and per class and round m times the best flight
        bound = float(sigma.sum()) + float(np.maximum(
            y_gain - pi[y_ok] - sigma[y_target], 0.0).sum())
        added = False
        complete_all = True

        def offer(c: int, nn: int, route: Any) -> None:
            nonlocal added
            route = [int(t) for t in route if int(t) >= 0]
            gain = float(lp_pi[nn, route].sum()) - float(lp_mu[c, nn])
            if add(c, route) and gain > 1e-7 * max(1.0, abs(float(lp_mu[c, nn]))):
                added = True

        for c, (u, dist, hover, ok, ng_nodes, ng_pos, cap, cost, completion,
                half, open_end) in enumerate(data):
            mine = [k for k, (owner, _) in enumerate(columns) if owner == c]
            for nn in range(rounds):
                if m[c, nn] == 0:
                    continue
                prize = np.where(ok, pi[nn], 0.0)
                value = _fractional_knapsack(prize, cost, cap)
                tol = 1e-7 * max(1.0, abs(float(mu[c, nn])))
                # heuristic pricing first: the best known flights of the
                # class, improved by dropping and inserting targets; its best
                # prize is a flight's, so the labelling need only beat it
                found = 0.0
                if mine and not budget.exhausted():  # (columns only: skipped at the limit)
                    gains = [sum(prize[j] * t for j, t in columns[k][1]) for k in mine]
                    for k in np.argsort(gains)[::-1][:heuristic_seeds]:
                        route, got = _improve(orders[mine[k]], prize, dist, hover, float(b[u]),
                                              float(scenario.batteries[u]), n)
                        found = max(found, got)
                        if got > mu[c, nn] + tol:
                            offer(c, nn, route)
                if not exact:
                    complete_all = False
                    if n <= min(ng_limit, 128):
                        # a fast labelling that keeps elementary flights only
                        # and compares labels without their ng-memory: not a
                        # bound (it may lose flights), but it finds many good
                        # columns for a tenth of the exact pricing's time
                        label_cap = _label_cap(1)
                        clock = time.perf_counter()
                        _, _, _, elem, route, more, _, made = best_ng_route(
                            dist, n, np.ascontiguousarray(prize), hover, float(b[u]),
                            float(scenario.batteries[u]), ng_nodes, ng_pos, label_cap,
                            float(mu[c, nn]), _MORE, completion, found, half, True,
                            deadline, open_end=open_end)
                        if made > 1_000:
                            pace[1] = made / max(time.perf_counter() - clock, 1e-6)
                        for row in more:
                            offer(c, nn, row)
                        if elem > mu[c, nn] + tol:
                            offer(c, nn, route)
                elif n <= ng_limit and not budget.exhausted():
                    label_cap = _label_cap(0)
                    clock = time.perf_counter()
                    best, ng_route, complete, elem, route, more, frontier, made = (
                        best_ng_route(dist, n, np.ascontiguousarray(prize), hover,
                                      float(b[u]), float(scenario.batteries[u]), ng_nodes,
                                      ng_pos, label_cap, float(mu[c, nn]), _MORE, completion, found,
                                      half, False, deadline, open_end=open_end))
                    _log.debug("labelling class %d round %d: %d labels (cap %d), %s, %.2f s, "
                               "best %.4g, mu %.4g, frontier %.4g", c, nn, made, label_cap,
                               "complete" if complete else "cut short",
                               time.perf_counter() - clock, best, mu[c, nn], frontier)
                    if made > 1_000:
                        pace[0] = made / max(time.perf_counter() - clock, 1e-6)
                    for row in more:  # more columns a pricing round: fewer LP solves
                        offer(c, nn, row)
                    # no elementary flight beats max(best, mu) (complete),
                    # nor max(best, mu, frontier) (cut short: _labelling)
                    value = min(value, max(float(best), float(frontier)))
                    if not complete or best > mu[c, nn] + tol:
                        complete_all = False  # some ng-route may still price out
                    if not complete:
                        cut_short[0] = True
                    if elem > mu[c, nn] + tol:
                        offer(c, nn, route)
                    if best > mu[c, nn] + tol:  # the ng-route itself (repeats count twice)
                        offer(c, nn, ng_route)
                else:
                    complete_all = False
                bound += m[c, nn] * max(mu[c, nn], value)
        return bound, added, complete_all

    lp_value, proven, iterations = best_bound, False, 0
    since_exact = 0  # iterations priced by the heuristic alone since the labelling
    stopped = "iterations"
    while iterations < max_iterations:
        iterations += 1
        # variables: y (n_y), then x[c, n, r] for every column and round
        n_cols = len(columns)
        x0 = n_y
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []
        # (A) y[i,n] - sum x <= 0: rows 0 .. n_y-1
        yi = np.flatnonzero(y_ok.ravel())
        rows += list(range(n_y))
        cols += list(range(n_y))
        vals += [1.0] * n_y
        for k, (_, visits) in enumerate(columns):
            for nn in range(rounds):
                var = x0 + k * rounds + nn
                for j, times in visits:
                    slot = int(y_index[nn, j])
                    if slot >= 0:
                        rows.append(slot)
                        cols.append(var)
                        vals.append(-float(times))
        # (B) sum_n y[i,n] <= 1: rows n_y .. n_y+n-1
        for idx, flat in enumerate(yi):
            rows.append(n_y + int(flat) % n)
            cols.append(idx)
            vals.append(1.0)
        # (C) sum_r x[c,n,r] <= m[c,n]
        base = n_y + n
        for k, (c, _) in enumerate(columns):
            for nn in range(rounds):
                rows.append(base + c * rounds + nn)
                cols.append(x0 + k * rounds + nn)
                vals.append(1.0)
        n_rows = base + len(classes) * rounds
        matrix = coo_matrix((vals, (rows, cols)), shape=(n_rows, x0 + n_cols * rounds)).tocsr()
        upper = np.concatenate([np.zeros(n_y), np.ones(n), m.ravel()])
        objective = -np.concatenate([y_gain, np.zeros(n_cols * rounds)])
        solved = _central_master(matrix, upper, -objective) if central_duals else None
        if solved is not None:
            lp_value, duals, x_all = solved
        else:  # the simplex (also when the interior point method fails)
            res = linprog(objective, A_ub=matrix, b_ub=upper, bounds=(0, None), method="highs")
            if res.status != 0:
                stopped = "lp"
                break
            lp_value = -float(res.fun)
            duals = -np.asarray(res.ineqlin.marginals)
            x_all = np.asarray(res.x)
        duals = np.maximum(duals, 0.0)  # (<= rows of a max problem)
        lp_pi = np.zeros((rounds, n))
        lp_pi[y_ok] = duals[:n_y]
        lp_sigma = duals[n_y:n_y + n]
        lp_mu = duals[base:].reshape(len(classes), rounds)
        # Wentges smoothing: price at a point between the best-bound duals so
        # far (the centre) and the LP's; both are dual feasible, so is the mix
        # and its Lagrangian bound is valid. A pricing that finds no column
        # of positive reduced cost at the LP's duals (a mis-price) is redone
        # at the LP's duals themselves.
        # heuristic pricing alone while it finds columns (an LP solve costs
        # less than a labelling), the labelling at least every few iterations
        cheap = None
        if heuristic_seeds > 0 and since_exact < heuristic_streak:
            bound, added, _ = _price(lp_pi, lp_sigma, lp_mu, lp_pi, lp_mu, exact=False)
            best_bound = min(best_bound, bound * (1 + 1e-9) + 1e-9)
            if added:
                since_exact += 1
                cheap = 0.0
        if cheap is not None:
            alpha = cheap
            if progress is not None:
                progress(iterations, best_bound, time.perf_counter() - started)
            _log.debug("iteration %d: LP %.6g, heuristic columns, bound %.6g, %d columns, "
                       "%.2f s", iterations, lp_value, best_bound, len(columns),
                       time.perf_counter() - started)
            if budget.exhausted():
                stopped = "interrupted" if interrupted() else "time"
                break
            continue
        since_exact = 0
        for alpha in ((smoothing, 0.0) if centre is not None and smoothing > 0 else (0.0,)):
            if alpha > 0 and centre is not None:
                pi = alpha * centre[0] + (1 - alpha) * lp_pi
                sigma = alpha * centre[1] + (1 - alpha) * lp_sigma
                mu = alpha * centre[2] + (1 - alpha) * lp_mu
            else:
                pi, sigma, mu = lp_pi, lp_sigma, lp_mu
            bound, added, complete_all = _price(pi, sigma, mu, lp_pi, lp_mu)
            if bound < best_bound:
                centre = (pi, sigma, mu)
            best_bound = min(best_bound, bound * (1 + 1e-9) + 1e-9)
            if added:
                break
        if progress is not None:
            progress(iterations, best_bound, time.perf_counter() - started)
        _log.debug("iteration %d: LP %.6g, Lagrangian %.6g, bound %.6g, %d columns, "
                   "smoothing %.2f, %.2f s", iterations, lp_value, bound, best_bound,
                   len(columns), alpha, time.perf_counter() - started)
        # (not once the neighbourhoods have grown: that would undo the growth)
        if cut_short[0] and not fell_back and ng_fallback is not None and phase == 0 \
                and not budget.exhausted():
            fell_back = True
            ng_sizes = (ng_fallback, *ng_sizes[phase:])
            phase = 0
            for entry in data:
                entry[4], entry[5] = ng_neighbourhoods(entry[1][:n, :n], ng_sizes[0])
            _log.debug("labelling cut short: ng-neighbourhoods of %d from now on", ng_sizes[0])
        was_cut, cut_short[0] = cut_short[0], False
        if complete_all and alpha == 0.0:  # no ng-route prices out: the LP is the
            # ng-route LP (a bound; the Lagrangian bound at its duals, already
            # in, is its dual value: an interior point's primal value may sit
            # a tolerance below the optimum, so only the simplex's is taken)
            if solved is None:
                best_bound = min(best_bound, lp_value * (1 + 1e-9) + 1e-9)
            x = x_all[x0:].reshape(n_cols, rounds).sum(axis=1)  # the LP's
            # (1e-6: an interior point leaves every column a trace above 0)
            uses_cycles = any(x[k] > 1e-6 and any(t > 1 for _, t in visits)  # columns
                              for k, (_, visits) in enumerate(columns[:n_cols]))
            if uses_cycles and phase + 1 < len(ng_sizes) and not budget.exhausted():
                # the LP leans on ng-routes that revisit a target: larger
                # neighbourhoods forbid more of them (a tighter LP), and the
                # columns that revisit leave the master
                phase += 1
                for entry in data:
                    entry[4], entry[5] = ng_neighbourhoods(entry[1][:n, :n], ng_sizes[phase])
                keep = [k for k, (_, visits) in enumerate(columns)
                        if all(t == 1 for _, t in visits)]
                columns[:] = [columns[k] for k in keep]
                orders[:] = [orders[k] for k in keep]
                seen.clear()
                seen.update(columns)
                _log.debug("ng-neighbourhoods of %d from now on", ng_sizes[phase])
                continue
            proven, stopped = True, "converged"
            break
        if best_bound <= lp_value * (1 + 1e-9) + 1e-9:  # the bounds met: the LP optimum
            proven, stopped = True, "converged"
            break
        if not added:  # nothing new prices out (round-off): the Lagrangian bound stays
            # (a labelling the time limit cut short: stopped by time)
            left = budget.left()
            stopped = ("interrupted" if interrupted() else "time") \
                if budget.exhausted() or (was_cut and left is not None and left < 1.0) \
                else "stalled"
            break
        if budget.exhausted():
            stopped = "interrupted" if interrupted() else "time"
            break
    gains = weights[:, None] * values[None, :]
    if np.allclose(gains, np.round(gains), rtol=0, atol=1e-9):  # W(N) is an integer:
        best_bound = float(np.floor(best_bound + 1e-6 * max(1.0, best_bound)))  # round down
    return RouteBound(value=best_bound, lp_value=lp_value, proven=proven,
                      iterations=iterations, columns=len(columns),
                      seconds=time.perf_counter() - started, stopped=stopped)


def _central_master(matrix: Any, upper: np.ndarray, gain: np.ndarray
                    ) -> tuple[float, np.ndarray, np.ndarray] | None:
    """max gain.x : matrix x <= upper, x >= 0 by HiGHS's interior point
    method without crossover: (value, row duals, x), or None if it failed.
    Its duals lie inside the optimal dual face rather than at a vertex."""
    from earlybird.engines.highs import new_highs, pass_model

    h = new_highs()
    h.setOptionValue("solver", "ipm")
    h.setOptionValue("run_crossover", "off")
    n_rows, n_cols = matrix.shape
    pass_model(h, gain, np.zeros(n_cols), np.full(n_cols, np.inf), matrix,
               np.full(n_rows, -np.inf), upper, None)
    h.run()
    status = h.getModelStatus()
    if h.modelStatusToString(status) != "Optimal":
        return None
    solution = h.getSolution()
    return (float(h.getInfo().objective_function_value), np.asarray(solution.row_dual),
            np.asarray(solution.col_value))


def _fractional_knapsack(prize: np.ndarray, cost: np.ndarray, capacity: float) -> float:
    """max sum prize x, sum cost x <= capacity, 0 <= x <= 1 (an upper bound on
    any flight's prize: each target costs at least its share of the flight)."""
    keep = prize > 0
    if not keep.any() or capacity <= 0:
        return 0.0
    p, w = prize[keep], cost[keep]
    free = w <= 0
    total = float(p[free].sum())
    p, w = p[~free], w[~free]
    order = np.argsort(-p / w, kind="stable")
    left = capacity
    for k in order:
        if w[k] <= left:
            total += float(p[k])
            left -= float(w[k])
        else:
            total += float(p[k]) * left / float(w[k])
            break
    return total


def _improve(route: list[int], prize: np.ndarray, dist: np.ndarray, hover: np.ndarray,
             per_metre: float, battery: float, depot: int) -> tuple[list[int], float]:
    """A flight made better for ``prize``: targets of no prize dropped, then
    the target of most prize per extra energy inserted at its cheapest place,
    while one fits the battery. Returns (flight, its prize); the prize counts
    a target once (the flight is elementary)."""
    route = list(dict.fromkeys(j for j in route if prize[j] > 0))
    path = np.array([depot, *route, depot])
    energy = per_metre * float(dist[path[:-1], path[1:]].sum()) + float(hover[route].sum())
    if energy > battery + 1e-9:  # not a flight of this class: start empty
        route, path, energy = [], np.array([depot, depot]), 0.0
    free = prize > 0
    free[route] = False
    while free.any():
        cand = np.flatnonzero(free)
        a, z = path[:-1], path[1:]
        extra = per_metre * (dist[a][:, cand] + dist[cand][:, z].T - dist[a, z][:, None])
        where = extra.argmin(axis=0)
        delta = extra[where, np.arange(len(cand))] + hover[cand]
        fits = energy + delta <= battery + 1e-9
        if not fits.any():
            break
        score = np.where(fits, prize[cand] / np.maximum(delta, 1e-12), -np.inf)
        k = int(score.argmax())
        j = int(cand[k])
        path = np.insert(path, where[k] + 1, j)
        energy += float(delta[k])
        free[j] = False
    route = [int(j) for j in path[1:-1]]
    return route, float(prize[route].sum())
