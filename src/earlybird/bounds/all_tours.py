"""Upper bounds on weighted coverage, to certify how far a plan is from the best.

Two bounds, for two questions:

- :func:`earlybird.solvers.opt.candidate_lp_bound`: no plan *over the same
  candidate tours* does better (the LP relaxation of Problem 2).
- :func:`all_tours_bound`: no plan *over any tours at all* does better. It
  needs no candidate set, so it certifies plans from any solver or from
  outside earlybird (``earlybird bound SCENARIO [PLAN]``).

Derivation of the all-tours bound (energy E = a_u * hover + b_u * metres)
----------------------------------------------------------------------------
Take any flight of drone u: a closed tour d_u -> v_1 -> ... -> v_k -> d_u
visiting the set S (k >= 1). Split every leg's length in two halves, one for
each end. Each vertex of the tour then holds half of the two legs incident
to it, and the halves add up to the tour length L exactly. Target i's two
legs go to two points of the multiset M_u(i) = (Psi minus i) plus {d_u, d_u}:
two different points when k >= 2, the depot twice for the one-target tour
(which flies the same leg out and back, hence the depot's two copies). So i
holds at least s_u(i) = (m1 + m2) / 2, the two smallest distances from i
to M_u(i). The depot holds at least the distance to its nearest target,
sigma_u = min_i |d_u i|. Hence every feasible flight satisfies

    sum_{i in S} c_u(i) <= b_u - b * sigma_u,  c_u(i) = a * hover_i + b * s_u(i),

and a target i can be in a flight of u only if a * hover_i + 2 b |d_u i| <= b_u
(triangle inequality). Any plan, over N rounds, then gives a feasible point
of the LP

    max  sum_{i,u,n} value_i w(n) x[i,u,n]
    s.t. sum_i c_u(i) x[i,u,n] <= b_u - b sigma_u   for every drone u and round n
         sum_{u,n} x[i,u,n] <= 1                    for every target i
         0 <= x <= 1, x[i,u,n] = 0 where i is out of u's reach, u does not
         fly in round n (rounds_available) or i is not released (release_round)

(x[i,u,n] = 1 when u inspects i first, in round n), so the LP optimum is an
upper bound on W(N) over all tours. Valid for heterogeneous drones (depot,
battery; speed does not enter the linear model) and any target values.
It is loose where the flights to and from the targets dominate the
battery (far depots, small batteries): the shares count only the legs near
each target.

A spanning-tree row per round (how many targets one round can hold)
--------------------------------------------------------------------
The shares see each target alone; together the flights of a round must
also connect every target they inspect. Let S be the targets that the
drones flying in round n inspect (A_n: those drones). Contract their depots
into one root; the union of their tours then connects S and the root, so
it holds a spanning tree of S + root: a forest of |S| edges in the graph G
over the reachable targets and the root (a target-target edge weighs the
straight-line distance, at most the leg; a target-root edge the nearest
depot of A_n). In a matroid the greedy's first k elements are a lightest
independent set of k elements, so any forest of k edges in G weighs at
least F_k, the sum of the k lightest edges of G's minimum spanning tree.
Each flight has b_u L_u + a_u H_u <= B_u (L_u its metres, H_u its hover
seconds), so L_u <= B_u / b_u - r H_u with r = min_{A_n} a_u / b_u, and the
hover of S is at least h_k, the k smallest hovers. Hence

    F_|S| + r h_|S| <= C_n = sum_{u in A_n} B_u / b_u,

which caps |S| at k_n, and the LP gets the row sum_{i,u} x[i,u,n] <= k_n
(a plan's point inspects at most |S| targets first in round n). On the
paper preset (650 targets, 5 drones) k_1 is 641-643: round 1 cannot hold
every target, which the knapsack rows alone do not see on every seed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from earlybird.bounds.lp import maximise_x
from earlybird.model.energy import linear_form
from earlybird.model.scenario import Scenario


@dataclass(frozen=True)
class Bound:
    """An upper bound on weighted coverage and how it was obtained."""

    value: float
    method: str

    def gap(self, objective: float) -> float:
        """Relative gap (bound - objective) / bound, 0 when the bound is 0."""
        return 0.0 if self.value <= 0 else max(0.0, (self.value - objective) / self.value)


def target_shares(scenario: Scenario) -> np.ndarray:
    """s_u(i): half the two smallest distances from i to M_u(i), shape (|U|, |Psi|)."""
    xy = scenario.target_xy
    n = len(xy)
    k = min(3, n)
    dist, _ = cKDTree(xy).query(xy, k=k)
    dist = np.asarray(dist).reshape(n, k)  # k = 1 (one target) gives a flat array
    # Two nearest other targets (inf when there are fewer than two others).
    others = np.full((n, 2), np.inf)
    others[:, : k - 1] = dist[:, 1:k]
    shares = np.empty((scenario.num_drones, n))
    for u in range(scenario.num_drones):
        depot = scenario.depot_distance_m[u]
        candidates = np.column_stack([others, depot, depot])  # the depot counts twice
        two = np.sort(candidates, axis=1)[:, :2]
        shares[u] = two.sum(axis=1) / 2.0
    return shares


@dataclass(frozen=True)
class KnapsackLP:
    """The all-tours LP (module docstring), ``max objective.x : matrix x <=
    row_upper, 0 <= x <= col_upper``: column n * len(pair_u) + p is x[i, u, n]
    for the p-th admissible pair (u, i) = (pair_u[p], pair_i[p]); rows, a
    knapsack per drone and round (row n * |U| + u), then one per target."""

    pair_u: np.ndarray
    pair_i: np.ndarray
    reach: np.ndarray
    """reach[u, i]: the pair is admissible (i within u's reach and its share)."""
    col_round: np.ndarray
    """Each column's round n (0-based): a column is n * len(pair_u) + p."""
    matrix: sp.csr_matrix
    row_upper: np.ndarray
    objective: np.ndarray
    col_upper: np.ndarray


def knapsack_lp(scenario: Scenario) -> KnapsackLP | None:
    """The all-tours LP; None when no round counts or nothing can be inspected.

    Raises
    ------
    ValueError
        For an energy model with no linear form (``linear_coefficients``).
    """
    a, b = linear_form(scenario)  # per drone; any model linear in hover and metres
    n_rounds = scenario.effective_rounds
    if n_rounds == 0:
        return None
    n_drones, n_targets = scenario.num_drones, scenario.num_targets
    cost = a[:, None] * scenario.hover_s[None, :] + b[:, None] * target_shares(scenario)
    capacity = scenario.batteries - b * scenario.depot_distance_m.min(axis=1)
    reach = scenario.reachable & (capacity[:, None] >= cost - 1e-12)
    pair_u, pair_i = np.nonzero(reach)  # admissible (drone, target) pairs
    n_pairs = len(pair_u)
    if n_pairs == 0:
        return None
    n_cols = n_rounds * n_pairs
    col_round = np.repeat(np.arange(n_rounds), n_pairs)
    col_pair = np.tile(np.arange(n_pairs), n_rounds)
    knapsack = sp.csr_matrix(
        (cost[pair_u[col_pair], pair_i[col_pair]],
         (col_round * n_drones + pair_u[col_pair], np.arange(n_cols))),
        shape=(n_rounds * n_drones, n_cols))
    once = sp.csr_matrix((np.ones(n_cols), (pair_i[col_pair], np.arange(n_cols))),
                         shape=(n_targets, n_cols))
    # a drone flies only in its rounds, a target counts only from its release
    col_upper = np.ones(n_cols)
    col_upper[~scenario.available[pair_u[col_pair], col_round]] = 0.0
    col_upper[col_round + 1 < scenario.release[pair_i[col_pair]]] = 0.0
    return KnapsackLP(
        pair_u=pair_u, pair_i=pair_i, reach=reach, col_round=col_round,
        matrix=sp.vstack([knapsack, once], format="csr"),
        row_upper=np.concatenate([np.tile(capacity, n_rounds), np.ones(n_targets)]),
        objective=scenario.round_weights[col_round] * scenario.values[pair_i[col_pair]],
        col_upper=col_upper)


def all_tours_bound(scenario: Scenario, time_limit: float | None = None) -> Bound:
    """An upper bound on W(N) over every possible plan (module docstring).

    Raises
    ------
    ValueError
        For an energy model with no linear form (``linear_coefficients``).
    """
    from earlybird.model.wind import calm_relaxation

    scenario = calm_relaxation(scenario)  # wind: a relaxation, valid (its docstring)
    started = time.perf_counter()
    lp = knapsack_lp(scenario)
    if lp is None:
        return Bound(0.0, "all-tours knapsack LP")
    a, b = linear_form(scenario)
    n_rounds = scenario.effective_rounds
    n_pairs = len(lp.pair_u)
    n_cols = n_rounds * n_pairs
    col_round, reach = lp.col_round, lp.reach
    matrix, row_upper, objective, col_upper = lp.matrix, lp.row_upper, lp.objective, lp.col_upper
    value, x = maximise_x(objective, matrix, row_upper, col_upper, time_limit)
    # the spanning-tree rows (at most k_n targets first inspected in round n),
    # added where the optimum breaks them, until it breaks none (they seldom
    # bind, and the LP is slower with them: paper-650, 2 s against 12 s)
    targets = np.flatnonzero(reach.any(axis=0))
    caps: dict[tuple[int, ...], int] = {}
    k = np.empty(n_rounds)
    for n in range(n_rounds):
        flying = tuple(int(u) for u in np.flatnonzero(scenario.available[:, n]))
        if flying not in caps:
            caps[flying] = round_capacity(scenario, targets, list(flying), a, b)
        k[n] = caps[flying]
    rows: list[int] = []
    while True:
        per_round = np.bincount(col_round, weights=x, minlength=n_rounds)
        broken = [n for n in range(n_rounds) if per_round[n] > k[n] + 1e-6 and n not in rows]
        if not broken or (time_limit is not None and time.perf_counter() - started > time_limit):
            break
        rows += broken
        tree = sp.csr_matrix((np.ones(n_pairs * len(broken)),
                              (np.repeat(np.arange(len(broken)), n_pairs),
                               np.concatenate([np.arange(n * n_pairs, (n + 1) * n_pairs)
                                               for n in broken]))),
                             shape=(len(broken), n_cols))
        matrix = sp.vstack([matrix, tree], format="csr")
        row_upper = np.concatenate([row_upper, k[broken]])
        left = None if time_limit is None else max(time_limit - (time.perf_counter() - started),
                                                    0.01)
        value, x = maximise_x(objective, matrix, row_upper, col_upper, left)
    # Never above "everything reachable, in round 1".
    trivial = float(scenario.values[reach.any(axis=0)].sum() * scenario.round_weights[0])
    # Inflate by the LP tolerances so that round-off never makes it invalid.
    return Bound(min(value * (1 + 1e-7) + 1e-7, trivial), "all-tours knapsack LP")


def round_capacity(scenario: Scenario, targets: np.ndarray, flying: list[int],
                   a: np.ndarray, b: np.ndarray) -> int:
    """k_n: at most this many of ``targets`` (indices) are inspected in a
    round that the drones ``flying`` fly, by the spanning-tree argument of
    the module docstring (``a``, ``b``: each drone's energy per hover second
    and per metre). ``len(targets)`` when the argument gives nothing."""
    from scipy.sparse.csgraph import minimum_spanning_tree

    m = len(targets)
    if m == 0 or not flying:
        return 0 if not flying else m
    if np.any(b[flying] <= 0):
        return m  # a drone that flies for free: no cap on metres
    budget = float(np.sum(scenario.batteries[flying] / b[flying]))
    rate = float(np.min(a[flying] / b[flying]))
    root = scenario.depot_distance_m[flying][:, targets].min(axis=0)  # (m,)
    xy = scenario.target_xy[targets]
    rows, cols = _tree_edges(xy)
    weight = np.hypot(*(xy[rows] - xy[cols]).T)
    # the root is node m; an edge of weight 0 would vanish from a sparse
    # matrix, so every weight is raised by a tiny amount and lowered after
    tiny = 1e-9
    graph = sp.coo_matrix((np.concatenate([weight, root]) + tiny,
                           (np.concatenate([rows, np.full(m, m)]),
                            np.concatenate([cols, np.arange(m)]))), shape=(m + 1, m + 1))
    edges = np.sort(np.asarray(minimum_spanning_tree(graph.tocsr()).data) - tiny)
    if len(edges) < m:  # (never: the root reaches every target)
        return m
    cost = np.cumsum(np.maximum(edges, 0.0)) + rate * np.cumsum(np.sort(scenario.hover_s[targets]))
    # the largest k with cost[k-1] <= budget (a little slack for round-off)
    return int(np.searchsorted(cost, budget * (1 + 1e-9) + 1e-9, side="right"))


def _tree_edges(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of points (each once) that hold a minimum spanning tree of the
    points under straight-line distance: all pairs for few points, else the
    Delaunay triangulation's edges (which contain one), every duplicate point
    tied to the vertex it coincides with."""
    m = len(xy)
    if m < 2:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    if m <= 1500:
        rows, cols = np.triu_indices(m, 1)
        return rows, cols
    from scipy.spatial import Delaunay, QhullError

    try:
        tri = Delaunay(xy)
    except QhullError:  # all on a line, say: every pair (a line's MST is its own)
        rows, cols = np.triu_indices(m, 1)
        return rows, cols
    simplices = tri.simplices
    pairs = np.vstack([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [0, 2]]])
    if len(tri.coplanar):  # points qhull left out (duplicates): to their vertex
        pairs = np.vstack([pairs, tri.coplanar[:, [0, 2]]])
    # each pair once (a sparse matrix adds up repeated entries: an edge of
    # two triangles would weigh double)
    pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    return pairs[:, 0], pairs[:, 1]
