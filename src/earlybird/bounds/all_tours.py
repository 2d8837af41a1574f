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

Landing elsewhere
-----------------
A flight that ends at u's landing point l_u is a path d_u -> v_1 -> ... ->
v_k -> l_u; the same halving holds. Target i's two legs go to two points of
M_u(i) = (Psi minus i) plus {d_u, l_u} (the one-target flight flies d_u -> i
-> l_u), and the two ends hold at least sigma_u = (min_i |d_u i| + min_i
|i l_u|) / 2, which is the depot's nearest target again when l_u = d_u
(:func:`end_metres`). A target is within reach when a * hover_i + b (|d_u i|
+ |i l_u|) <= b_u. The LP above holds as it is, with these shares and
sigma_u.

A spanning-tree row per round (how many targets one round can hold)
--------------------------------------------------------------------
The shares see each target alone; together the flights of a round must
also connect every target they inspect. Let S be the targets that the
drones flying in round n inspect (A_n: those drones). Contract their depots
and landing points into one root; the union of their tours then connects S
and the root, so it holds a spanning tree of S + root: a forest of |S|
edges in the graph G over the reachable targets and the root (a
target-target edge weighs the straight-line distance, at most the leg; a
target-root edge the nearest depot or landing point of A_n). In a matroid
the greedy's first k elements are a lightest independent set of k
elements, so any forest of k edges in G weighs at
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

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from earlybird.bounds.lp import maximise_x
from earlybird.bounds.relaxation import calm_relaxation
from earlybird.model.energy import linear_form
from earlybird.model.scenario import Scenario
from earlybird.stopping import Budget


@dataclass(frozen=True)
class Bound:
    """An upper bound on weighted coverage and how it was obtained."""

    value: float
    method: str
    converged: bool = True
    """Whether the LP was solved to its optimum (else a higher, still valid, value)."""

    def gap(self, objective: float) -> float:
        """Relative gap (bound - objective) / bound, 0 when the bound is 0."""
        return 0.0 if self.value <= 0 else max(0.0, (self.value - objective) / self.value)


def target_shares(scenario: Scenario) -> np.ndarray:
    """s_u(i): half the two smallest distances from i to M_u(i), shape (|U|, |Psi|).

    M_u(i) holds the other targets, u's depot and where u's flights end: its
    depot again, or its landing point (module docstring, "Landing
    elsewhere")."""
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
        depot, end = scenario.depot_distance_m[u], scenario.return_distance_m[u]
        candidates = np.column_stack([others, depot, end])  # (closed: the depot twice)
        two = np.sort(candidates, axis=1)[:, :2]
        shares[u] = two.sum(axis=1) / 2.0
    return shares


def end_metres(scenario: Scenario) -> np.ndarray:
    """sigma_u, (|U|,): what the ends of any flight of drone u hold of its
    length, half of its depot's nearest target and half of its end's (its
    landing point, or its depot again): the smallest distance from the depot
    to a target when flights come home (module docstring)."""
    return (scenario.depot_distance_m.min(axis=1)
            + scenario.return_distance_m.min(axis=1)) / 2.0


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
    capacity = scenario.batteries - b * end_metres(scenario)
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


LP_COLUMNS = 400_000
"""Up to this many columns the all-tours LP is solved exactly (HiGHS); above,
and whenever the time runs out first, the bound is the best value of its
dual found by :func:`_dual_descent` (valid at any point)."""


def all_tours_bound(scenario: Scenario, time_limit: float | None = None,
                    budget: Budget | None = None) -> Bound:
    """An upper bound on W(N) over every possible plan (module docstring).

    First a fast descent on the LP's dual (:func:`_dual_descent`: every dual
    point bounds the LP from above, so it is valid whenever it stops), then,
    for an LP of at most :data:`LP_COLUMNS` columns and in the time left,
    the LP itself (``converged``). ``time_limit`` (or ``budget``, a
    caller's; Ctrl-C too) covers both: stopped early, the bound is higher
    than the LP optimum, never lower.

    Raises
    ------
    ValueError
        For an energy model with no linear form (``linear_coefficients``).
    """

    budget = budget if budget is not None else Budget(time_limit)
    scenario = calm_relaxation(scenario)  # wind: a relaxation, valid (its docstring)
    dual = _KnapsackDual.of(scenario)
    if dual is None:
        return Bound(0.0, "all-tours knapsack LP")
    n_cols = int(dual.allowed_count())
    exact = n_cols <= LP_COLUMNS
    value = _dual_descent(dual, budget.share(0.25) if exact else budget)
    converged = False
    if exact and not budget.exhausted():
        try:
            value = min(value, _lp_value(scenario, dual, budget))
            converged = True
        except RuntimeError:  # the time ran out: the dual's value stands
            pass
    # Inflate by the LP tolerances so that round-off never makes it invalid.
    return Bound(min(value * (1 + 1e-7) + 1e-7, dual.trivial), "all-tours knapsack LP",
                 converged=converged)


def _lp_value(scenario: Scenario, dual: _KnapsackDual, budget: Budget) -> float:
    """The all-tours LP's optimum with the spanning-tree rows, added where
    the optimum breaks them, until it breaks none (they seldom bind, and the
    LP is slower with them: paper-650, 2 s against 12 s). Raises
    RuntimeError when the budget ends first."""
    lp = knapsack_lp(scenario)
    assert lp is not None
    n_pairs = len(lp.pair_u)
    n_rounds = scenario.effective_rounds
    n_cols = n_rounds * n_pairs
    matrix, row_upper = lp.matrix, lp.row_upper
    rows: list[int] = []
    while True:
        if budget.exhausted():
            raise RuntimeError("stopped")
        value, x = maximise_x(lp.objective, matrix, row_upper, lp.col_upper, budget.left())
        per_round = np.bincount(lp.col_round, weights=x, minlength=n_rounds)
        broken = [n for n in range(n_rounds)
                  if per_round[n] > dual.tree[n] + 1e-6 and n not in rows]
        if not broken:
            return value
        rows += broken
        tree = sp.csr_matrix((np.ones(n_pairs * len(broken)),
                              (np.repeat(np.arange(len(broken)), n_pairs),
                               np.concatenate([np.arange(n * n_pairs, (n + 1) * n_pairs)
                                               for n in broken]))),
                             shape=(len(broken), n_cols))
        matrix = sp.vstack([matrix, tree], format="csr")
        row_upper = np.concatenate([row_upper, dual.tree[broken]])


@dataclass(frozen=True)
class _KnapsackDual:
    """The all-tours LP (module docstring) with its spanning-tree rows, seen
    from its dual. Column (n, u, i) exists where i is within u's reach and
    share (``reach``), u flies in round n and i is released by then; its
    profit is w(n) value_i and its weight ``cost[u, i]`` in the knapsack of
    (u, n), of size ``capacity[u]``; at most ``tree[n]`` targets are first
    inspected in round n; each target once. For multipliers mu[u, n] >= 0
    (knapsacks) and rho[n] >= 0 (trees), the best multiplier of target i is
    lambda_i = max(0, max over its columns of profit - weight mu - rho), and

        D(mu, rho) = sum_(u, n flying) capacity_u mu[u, n] + sum_n tree_n rho_n
                     + sum_i lambda_i

    is the value of a feasible point of the LP's dual: by weak duality it
    bounds the LP, hence W(N) of every plan, whatever (mu, rho) is."""

    profit: np.ndarray      # (N', |Psi|)
    cost: np.ndarray        # (|U|, |Psi|)
    capacity: np.ndarray    # (|U|,)
    reach: np.ndarray       # (|U|, |Psi|)
    flying: np.ndarray      # (|U|, N')
    released: np.ndarray    # (N', |Psi|)
    tree: np.ndarray        # (N',)
    trivial: float

    @classmethod
    def of(cls, scenario: Scenario) -> _KnapsackDual | None:
        a, b = linear_form(scenario)  # per drone; any model linear in hover and metres
        n_rounds = scenario.effective_rounds
        if n_rounds == 0:
            return None
        cost = a[:, None] * scenario.hover_s[None, :] + b[:, None] * target_shares(scenario)
        capacity = scenario.batteries - b * end_metres(scenario)
        reach = scenario.reachable & (capacity[:, None] >= cost - 1e-12)
        if not reach.any():
            return None
        flying = np.ascontiguousarray(scenario.available[:, :n_rounds])
        released = np.arange(1, n_rounds + 1)[:, None] >= scenario.release[None, :]
        targets = np.flatnonzero(reach.any(axis=0))
        caps: dict[tuple[int, ...], int] = {}
        tree = np.empty(n_rounds)
        for n in range(n_rounds):
            flyers = tuple(int(u) for u in np.flatnonzero(flying[:, n]))
            if flyers not in caps:
                caps[flyers] = round_capacity(scenario, targets, list(flyers), a, b)
            tree[n] = caps[flyers]
        profit = np.outer(scenario.round_weights[:n_rounds], scenario.values)
        # Never above "everything reachable, in round 1" (D at mu = rho = 0 is this
        # or less).
        trivial = float(scenario.values[reach.any(axis=0)].sum() * scenario.round_weights[0])
        return cls(profit, cost, capacity, reach, flying, released, tree, trivial)

    def allowed_count(self) -> int:
        """How many columns the LP has."""
        per_round = self.flying.T.astype(float) @ self.reach.astype(float)  # (N', |Psi|)
        return int((per_round * self.released).sum())

    def gains(self, n: int, mu: np.ndarray, rho: float) -> np.ndarray:
        """(|U|, |Psi|) profit - weight * mu[u, n] - rho of round n's columns
        (-inf where a column does not exist)."""
        out = self.profit[n][None, :] - self.cost * mu[:, n][:, None] - rho
        ok = self.reach & self.flying[:, n][:, None] & self.released[n][None, :]
        return np.where(ok, out, -np.inf)

    def value(self, mu: np.ndarray, rho: np.ndarray) -> float:
        """D(mu, rho) (class docstring): a valid bound for any mu, rho >= 0."""
        best = np.zeros(self.cost.shape[1])
        for n in range(len(self.tree)):
            np.maximum(best, self.gains(n, mu, float(rho[n])).max(axis=0), out=best)
        return float((self.capacity[:, None] * mu * self.flying).sum()
                     + (self.tree * rho).sum() + best.sum())

    def smoothed(self, mu: np.ndarray, rho: np.ndarray, eps: float
                 ) -> tuple[float, np.ndarray, np.ndarray, float]:
        """D with each lambda_i's max replaced by eps * log-sum-exp (an upper
        envelope, smooth), its gradient in (mu, rho), and D itself."""
        n_rounds = len(self.tree)
        top = np.zeros(self.cost.shape[1])
        for n in range(n_rounds):
            np.maximum(top, self.gains(n, mu, float(rho[n])).max(axis=0), out=top)
        total = np.exp(-top / eps)  # the lambda_i = 0 piece
        weights = []
        for n in range(n_rounds):
            w = np.exp((self.gains(n, mu, float(rho[n])) - top[None, :]) / eps)
            weights.append(w)
            total += w.sum(axis=0)
        grad_mu = self.capacity[:, None] * self.flying
        grad_rho = self.tree.copy()
        grad_mu = grad_mu.astype(float)
        for n, w in enumerate(weights):
            w /= total[None, :]
            grad_mu[:, n] -= (w * self.cost).sum(axis=1)
            grad_rho[n] -= w.sum()
        base = float((self.capacity[:, None] * mu * self.flying).sum() + (self.tree * rho).sum())
        smooth = base + float((top + eps * np.log(total)).sum())
        return smooth, grad_mu, grad_rho, base + float(top.sum())


def _dual_descent(dual: _KnapsackDual, budget: Budget) -> float:
    """The least D(mu, rho) found by L-BFGS-B on its smoothed form, the
    smoothing shrinking from 10 % to 0.001 % of the largest profit. Each
    point evaluated is a valid bound (weak duality), so any stop is safe;
    it approaches the LP's optimum without solving it (linear time per
    evaluation in the columns), for LPs too large for a simplex in the time."""
    from scipy.optimize import minimize

    n_drones, n_rounds = dual.flying.shape
    scale = float(dual.profit.max())
    if scale <= 0:
        return 0.0
    best = [min(dual.trivial, dual.value(np.zeros((n_drones, n_rounds)), np.zeros(n_rounds)))]
    z = np.zeros(n_drones * n_rounds + n_rounds)

    class _Stop(Exception):
        pass

    for frac in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5):
        eps = frac * scale

        def objective(z: np.ndarray, eps: float = eps) -> tuple[float, np.ndarray]:
            if budget.exhausted():
                raise _Stop
            mu = z[: n_drones * n_rounds].reshape(n_drones, n_rounds)
            rho = z[n_drones * n_rounds:]
            smooth, g_mu, g_rho, exact = dual.smoothed(mu, rho, eps)
            best[0] = min(best[0], exact)
            return smooth / scale, np.concatenate([g_mu.ravel(), g_rho]) / scale

        try:
            res = minimize(objective, z, jac=True, method="L-BFGS-B",
                           bounds=[(0.0, None)] * len(z),
                           options={"maxiter": 300, "ftol": 1e-13})
            z = res.x
        except _Stop:
            break
    return best[0]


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
    # the root: the depots and landing points of the drones flying, contracted
    root = np.minimum(scenario.depot_distance_m[flying][:, targets],
                      scenario.return_distance_m[flying][:, targets]).min(axis=0)  # (m,)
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
