"""An upper bound on W(N) from the legs of each round's flights: the tour LP.

The all-tours bound (:mod:`earlybird.bounds.all_tours`) charges each target its
share of two legs to its nearest neighbours, whichever targets the flight
takes; the route bound (:mod:`earlybird.bounds.route`) prices whole flights,
but its labelling is out of reach beyond a few hundred targets, where a
flight holds forty or more. This bound sits between them: per round, the
legs that the round's flights fly, as a fractional 2-matching that must
connect every target it serves to a depot (subtour elimination cuts, added
as they are broken), within the round's batteries.

Derivation (energy E = a_u hover + b_u metres)
----------------------------------------------
Take any plan, and in round n the flights of the drones A_n flying then.
Without loss of generality a flight visits only the targets first inspected
in it (skipping another shortens no leg: legs obey the triangle inequality,
and saves its hover), so each target first inspected in round n lies on
exactly one flight of round n. Contract the depots of A_n into one root.
The graph G over the reachable targets holds the edges to each target's K
nearest (straight-line distance, at most the leg), a root edge per target
(its shortest leg to a depot of A_n) and a *stub* per target, which stands
for half of any other leg: a leg between p and q that is not an edge of G
is at least d_K(p) and d_K(q) long (p, q not among each other's K nearest),
so at least d_K(p)/2 + d_K(q)/2. Map the round's flights onto G: every leg
between targets is its edge (value 1) or a stub at each end, a leg to a
depot is the target's root edge (value 2 for a one-target flight). Then

    degree:   x(edges at i) + r_i + s_i = 2 y_i          (y_i = sum_u x[i,u,n])
    links:    x_e <= y_i, y_j   for e = (i, j)           (an edge of a round's flight
                                                          joins two of its targets)
    root:     r(all) <= 2 |A_n|                          (two depot legs a flight)
    cuts:     x(delta(S)) + r(S) + s(S) >= 2 y_k         (k in S; S without the root)

(a flight through k leaves any S that holds k twice: by edges across the
cut, or by legs from S that are stubs at their end in S or root edges).
Every flight of drone u has b_u L + a_u H <= B_u (L its metres, H its
hover seconds), so L <= beta - rho H with beta = max_{A_n} B_u / b_u and
rho = min_{A_n} a_u / b_u; summed over the flights, whose number is r(all)/2,

    budget:   len(x) + len_root(r) + stub(s) + rho hover(y) <= beta r(all) / 2
    total:    len(x) + len_root(r) + stub(s) + rho hover(y) <= sum_{A_n} B_u / b_u

The first is what keeps one long "flight" from taking two drones' batteries
(it must pay two more depot legs to do so). Together with the all-tours
bound's rows (a knapsack per drone and round, each target once), any plan
is a point of this LP, so its optimum over the rows found so far bounds
W(N) of every plan; each solve to optimality is a valid bound, cuts only
lower it. Round n's block (its edges and rows) is added once the LP puts
coverage in round n: a round without one keeps the all-tours rows, which
are valid too.

Cuts are separated per round block: the connected components of the
support graph (edges of positive value) first, then, when none is broken,
a maximum flow from the root to each target (scipy's
:func:`scipy.sparse.csgraph.maximum_flow`), the cut from its residual graph.

How far it goes (tight family, 1000 targets, docs/optimisation.md): the
bound drops from the all-tours 11015 to 10897 on seed 4, against plans of
10504-10540; one round of it serves at most 289 targets, against 351 for
the all-tours LP and 240 for the best plan found. It cannot go much
further: the LP serves most targets of a dense field in part, and a
half-weight tour through twice the targets of a region costs 1/sqrt(2) of
a whole tour through half of them (a tour's length grows as sqrt(n A)).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from earlybird.bounds.all_tours import knapsack_lp
from earlybird.bounds.relaxation import closed_relaxation
from earlybird.model.energy import linear_form
from earlybird.model.scenario import Scenario
from earlybird.stopping import Budget, interrupted

_log = logging.getLogger(__name__)

NEIGHBOURS = 10
"""K: each target's edges go to its K nearest targets (the rest are stubs)."""


@dataclass(frozen=True)
class TourBound:
    """What :func:`tour_lp_bound` found: the bound and the LP solves it took."""

    value: float
    """The bound: never below W(N) of any plan."""
    iterations: int
    """LP solves."""
    cuts: int
    blocks: int
    """Rounds with their legs modelled (the others keep the all-tours rows)."""
    seconds: float
    stopped: str = "converged"
    """converged (no broken cut found), stalled (the LP barely moved over
    the last solves), time, interrupted or lp (an LP not solved: the last
    optimum stands)."""


def tour_lp_bound(scenario: Scenario, time_limit: float | None = 60.0, *,
                  neighbours: int = NEIGHBOURS, max_iterations: int = 1000,
                  stall: int = 10, stall_tolerance: float = 1e-4,
                  progress: Any = None) -> TourBound:
    """The tour LP of the module docstring, solved by cutting planes.

    ``stall``: stop when ``stall`` solves in a row lowered the LP by less
    than ``stall_tolerance`` of its value in all (the tail of a cutting-plane
    run moves slowly; every value on the way is a bound).
    ``progress(iteration, bound, seconds)`` is called after each solve.

    Raises
    ------
    ValueError
        For an energy model with no linear form.
    """
    from earlybird.engines.highs import new_highs, pass_model, run_interruptible

    # wind: a relaxation; landing points: flights that come home (valid: docstrings)
    scenario = closed_relaxation(scenario)
    started = time.perf_counter()
    budget = Budget(time_limit)
    lp = knapsack_lp(scenario)  # the all-tours LP's columns and rows
    if lp is None:
        return TourBound(0.0, 0, 0, 0, time.perf_counter() - started)
    a, b = linear_form(scenario)
    rounds = scenario.effective_rounds
    pair_u, pair_i, col_round = lp.pair_u, lp.pair_i, lp.col_round
    n_pairs = len(pair_u)
    n_x = rounds * n_pairs
    targets = np.flatnonzero(lp.reach.any(axis=0))
    m = len(targets)
    local = np.full(scenario.num_targets, -1)
    local[targets] = np.arange(m)
    pair_j = local[pair_i]  # each pair's target, 0..m-1
    hover = scenario.hover_s[targets]
    xy = scenario.target_xy[targets]
    weights = scenario.round_weights[:rounds]
    gains = weights[:, None] * scenario.values[None, :]
    h = new_highs()
    pass_model(h, lp.objective, np.zeros(n_x), lp.col_upper, lp.matrix,
               np.full(len(lp.row_upper), -np.inf), lp.row_upper, None)
    blocks: list[_Block] = []
    modelled: set[int] = set()
    graphs: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {}
    gains_integral = np.allclose(gains, np.round(gains), rtol=0, atol=1e-9)
    trivial = float(scenario.values[targets].sum() * weights[0])

    def add_block(n: int, group: np.ndarray) -> None:
        """Round n's legs for the drones ``group`` (their depots one root)."""
        ok = np.isin(pair_u, group)
        members = np.unique(pair_j[ok])  # the targets they reach
        key = tuple(int(u) for u in group)
        if key not in graphs:  # (the same drones, the same graph in every round)
            graphs[key] = (members, *_graph(xy[members], neighbours))
        members, edges, length, stub = graphs[key]
        mb, n_edges = len(members), len(edges)
        where = np.full(m, -1)
        where[members] = np.arange(mb)
        # each member's y: the x of its pairs with the group's drones, in round n
        picks = np.flatnonzero(ok)
        owner = where[pair_j[picks]]
        order = np.argsort(owner, kind="stable")
        starts = np.searchsorted(owner[order], np.arange(mb + 1))
        y_cols = [n * n_pairs + picks[order[starts[j]:starts[j + 1]]] for j in range(mb)]
        first = h.getNumCol()
        blocks.append(_Block(first, members, edges, y_cols))
        # columns: edges, root edges, stubs (cost 0)
        count = n_edges + 2 * mb
        col_upper = np.concatenate([np.ones(n_edges), np.full(2 * mb, 2.0)])
        h.addCols(count, np.zeros(count), np.zeros(count), col_upper, 0,
                  np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))
        e_col = first + np.arange(n_edges)
        r_col = first + n_edges + np.arange(mb)
        s_col = first + n_edges + mb + np.arange(mb)
        rows: list[tuple[float, float, np.ndarray, np.ndarray]] = []
        # degree: 2 y_j - x(edges at j) - r_j - s_j = 0
        at: list[list[int]] = [[] for _ in range(mb)]
        for e, (i, j) in enumerate(edges):
            at[i].append(e)
            at[j].append(e)
        for j in range(mb):
            ys = y_cols[j]
            idx = np.concatenate([ys, e_col[at[j]], [r_col[j], s_col[j]]])
            val = np.concatenate([np.full(len(ys), 2.0), -np.ones(len(at[j]) + 2)])
            rows.append((0.0, 0.0, idx, val))
        rows.append((-np.inf, 2.0 * len(group), r_col, np.ones(mb)))
        if np.any(b[group] <= 0):  # someone flies for free: no cap on metres
            _add_rows(h, rows)
            return
        root = scenario.depot_distance_m[group][:, targets[members]].min(axis=0)
        beta = float(np.max(scenario.batteries[group] / b[group]))
        total = float(np.sum(scenario.batteries[group] / b[group]))
        rho = float(np.min(a[group] / b[group]))
        all_y = np.concatenate(y_cols)
        y_hover = np.concatenate([np.full(len(y_cols[j]), rho * hover[members[j]])
                                  for j in range(mb)])
        legs = np.concatenate([e_col, r_col, s_col])
        metres = np.concatenate([length, root, stub])
        rows.append((-np.inf, 0.0, np.concatenate([legs, all_y]),
                     np.concatenate([metres - np.concatenate([np.zeros(n_edges),
                                                              np.full(mb, beta / 2),
                                                              np.zeros(mb)]), y_hover])))
        rows.append((-np.inf, total, np.concatenate([legs, all_y]),
                     np.concatenate([metres, y_hover])))
        for e, (i, j) in enumerate(edges):  # links: x_e <= y_i, x_e <= y_j
            for end in (i, j):
                ys = y_cols[end]
                rows.append((-np.inf, 0.0, np.concatenate([[e_col[e]], ys]),
                             np.concatenate([[1.0], -np.ones(len(ys))])))
        _add_rows(h, rows)

    def model_round(n: int) -> None:
        modelled.add(n)
        flying = np.flatnonzero(scenario.available[:, n])
        if len(flying) == 0:
            return  # (every x of the round is 0 already)
        add_block(n, flying)  # (a block per drone: 285 against 289 on one round of the
        # tight family, in 60 s against 5: docs/optimisation.md)

    best = trivial
    iterations = cuts = 0
    history: list[float] = []
    stopped = "converged"
    while iterations < max_iterations:
        left = budget.left()
        if left is not None:  # (HiGHS's clock adds up over the runs of one model)
            h.setOptionValue("time_limit", h.getRunTime() + max(left, 0.01))
        if not run_interruptible(h):  # Ctrl-C and HiGHS would not stop: the best so far
            stopped = "interrupted"
            break
        iterations += 1
        if h.modelStatusToString(h.getModelStatus()) != "Optimal":
            # (HiGHS stops at the time left, a hair before the budget does)
            left = budget.left()
            stopped = ("interrupted" if interrupted() else
                       "time" if left is not None and left < 1.0 else "lp")
            break
        value = float(h.getInfo().objective_function_value)
        best = min(best, value * (1 + 1e-7) + 1e-7)
        history.append(value)
        x = np.asarray(h.getSolution().col_value)
        if progress is not None:
            progress(iterations, best, time.perf_counter() - started)
        _log.debug("tour LP %d: %.6g, %d cuts, %d blocks, %.1f s", iterations, value, cuts,
                   len(blocks), time.perf_counter() - started)
        if budget.exhausted():
            stopped = "interrupted" if interrupted() else "time"
            break
        per_round = np.bincount(col_round, weights=x[:n_x], minlength=rounds)
        fresh = [n for n in range(rounds) if n not in modelled and per_round[n] > 1e-6]
        if fresh:  # rounds the LP now uses get their legs modelled
            for n in fresh:
                model_round(n)
            continue
        added = 0
        for block in blocks:
            y = np.array([x[cols].sum() for cols in block.y_cols])
            mb, n_edges = len(block.members), len(block.edges)
            part = x[block.first:block.first + n_edges + 2 * mb]
            for S, k in _broken_cuts(part[:n_edges], part[n_edges:n_edges + mb],
                                     part[n_edges + mb:], y, block.edges, mb):
                inside = np.zeros(mb, bool)
                inside[S] = True
                cross = np.flatnonzero(inside[block.edges[:, 0]] != inside[block.edges[:, 1]])
                ys = block.y_cols[k]
                first = block.first
                idx = np.concatenate([first + cross, first + n_edges + S,
                                      first + n_edges + mb + S, ys])
                val = np.concatenate([np.ones(len(cross) + 2 * len(S)), np.full(len(ys), -2.0)])
                _add_rows(h, [(0.0, np.inf, idx, val)])
                added += 1
        cuts += added
        if added == 0:
            stopped = "converged"
            break
        if len(history) > stall and history[-1 - stall] - history[-1] < \
                stall_tolerance * max(abs(history[-1]), 1.0):
            stopped = "stalled"
            break
    else:
        stopped = "iterations"
    if gains_integral:  # W(N) is an integer: so may the bound be
        best = float(np.floor(best + 1e-6 * max(1.0, best)))
    return TourBound(value=min(best, trivial), iterations=iterations, cuts=cuts,
                     blocks=len(modelled), seconds=time.perf_counter() - started, stopped=stopped)


@dataclass
class _Block:
    """One round's legs for a group of drones: its first column, its targets
    (indices into the reachable ones), its edges (between those, locally
    numbered) and each target's y (the x columns that add up to it)."""

    first: int
    members: np.ndarray
    edges: np.ndarray
    y_cols: list[np.ndarray]


def _graph(xy: np.ndarray, neighbours: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges (each pair once) from each point to its ``neighbours`` nearest,
    their lengths, and each point's stub cost d_K / 2 (module docstring;
    with K or fewer others every pair is an edge, and no leg is a stub)."""
    m = len(xy)
    if m < 2:
        return np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(m)
    k = min(neighbours, m - 1)
    dist, near = cKDTree(xy).query(xy, k=k + 1)
    # every column: with a duplicate point, the point itself need not come first
    pairs = np.column_stack([np.repeat(np.arange(m), k + 1), near.ravel()])
    pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    length = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
    # a leg that is not an edge joins points that are not among each
    # other's k + 1 nearest (the point included): at least that far from each
    return pairs, length, dist[:, k] / 2


def _broken_cuts(edge_x: np.ndarray, root_x: np.ndarray, stub_x: np.ndarray, y: np.ndarray,
                 edges: np.ndarray, m: int, tolerance: float = 1e-4,
                 max_flows: int = 60) -> list[tuple[np.ndarray, int]]:
    """Sets S (without the root) and k in S with x(delta(S)) + r(S) + s(S)
    < 2 y_k: the support graph's components first; when none is broken, a
    maximum flow from the root to the targets of most y."""
    from scipy.sparse.csgraph import breadth_first_order, connected_components, maximum_flow

    out: list[tuple[np.ndarray, int]] = []
    used = edge_x > 1e-9
    support = sp.csr_matrix((np.ones(int(used.sum())), (edges[used, 0], edges[used, 1])),
                            shape=(m, m))
    count, label = connected_components(support, directed=False)
    order = np.argsort(label, kind="stable")
    bounds = np.searchsorted(label[order], np.arange(count + 1))
    for c in range(count):
        S = order[bounds[c]:bounds[c + 1]]
        k = int(S[np.argmax(y[S])])
        if y[k] < 10 * tolerance:
            continue
        if _cut_value(S, edge_x, root_x, stub_x, edges, m) < 2 * y[k] - tolerance:
            out.append((S, k))
    if out:
        return out
    # every component reaches the root: minimum cuts, from the root (node m)
    scale = 1e6
    out_cap = root_x + stub_x  # a stub may leave any S: an edge to the root
    rows = np.concatenate([edges[used, 0], edges[used, 1], np.arange(m), np.full(m, m)])
    cols = np.concatenate([edges[used, 1], edges[used, 0], np.full(m, m), np.arange(m)])
    caps = np.concatenate([edge_x[used], edge_x[used], out_cap, out_cap])
    graph = sp.csr_matrix((np.floor(caps * scale).astype(np.int32), (rows, cols)),
                          shape=(m + 1, m + 1))
    graph.sum_duplicates()
    done = np.zeros(m, bool)
    flows = 0
    for k in np.argsort(-y, kind="stable"):
        if y[k] < 0.05 or flows >= max_flows:
            break
        if done[k]:
            continue
        flows += 1
        result = maximum_flow(graph, m, int(k))
        if result.flow_value / scale >= 2 * y[k] - tolerance:
            continue
        residual = graph - result.flow
        residual.data[residual.data < 0] = 0
        residual.eliminate_zeros()
        reached = breadth_first_order(residual, m, directed=True, return_predecessors=False)
        S = np.setdiff1d(np.arange(m), reached)
        if k not in S or _cut_value(S, edge_x, root_x, stub_x, edges, m) >= 2 * y[k] - tolerance:
            continue  # (the rounding of capacities) not broken after all
        out.append((S, int(k)))
        done[S] = True
    return out


def _cut_value(S: np.ndarray, edge_x: np.ndarray, root_x: np.ndarray, stub_x: np.ndarray,
               edges: np.ndarray, m: int) -> float:
    inside = np.zeros(m, bool)
    inside[S] = True
    cross = inside[edges[:, 0]] != inside[edges[:, 1]]
    return float(edge_x[cross].sum() + root_x[S].sum() + stub_x[S].sum())


def _add_rows(h: Any, rows: list[tuple[float, float, np.ndarray, np.ndarray]]) -> None:
    """Append rows (lower, upper, column indices, values) to the HiGHS model."""
    if not rows:
        return
    lower = np.array([r[0] for r in rows], dtype=float)
    upper = np.array([r[1] for r in rows], dtype=float)
    starts = np.cumsum([0] + [len(r[2]) for r in rows[:-1]]).astype(np.int32)
    index = np.concatenate([np.asarray(r[2], dtype=np.int32) for r in rows])
    value = np.concatenate([np.asarray(r[3], dtype=float) for r in rows])
    h.addRows(len(rows), lower, upper, len(index), starts, index, value)
