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
         0 <= x <= 1, x[i,u,n] = 0 where i is out of u's reach

(x[i,u,n] = 1 when u inspects i first, in round n), so the LP optimum is an
upper bound on W(N) over all tours. Valid for heterogeneous drones (depot,
battery; speed does not enter the linear model) and any target values.
It is loose where the flights to and from the targets dominate the
battery (far depots, small batteries): the shares count only the legs near
each target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from earlybird.energy import linear_form
from earlybird.lp import maximise
from earlybird.scenario import Scenario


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


def all_tours_bound(scenario: Scenario, time_limit: float | None = None) -> Bound:
    """An upper bound on W(N) over every possible plan (module docstring).

    Raises
    ------
    ValueError
        For an energy model with no linear form (``linear_coefficients``).
    """
    a, b = linear_form(scenario)  # per drone; any model linear in hover and metres
    a, b = a[:, None], b[:, None]
    n_rounds = scenario.effective_rounds
    if n_rounds == 0:
        return Bound(0.0, "all-tours knapsack LP")
    n_drones, n_targets = scenario.num_drones, scenario.num_targets
    cost = a * scenario.hover_s[None, :] + b * target_shares(scenario)  # (|U|, |Psi|)
    capacity = scenario.batteries - b[:, 0] * scenario.depot_distance_m.min(axis=1)
    reach = scenario.reachable & (capacity[:, None] >= cost - 1e-12)
    pairs_u, pairs_i = np.nonzero(reach)  # admissible (drone, target) pairs
    n_pairs = len(pairs_u)
    if n_pairs == 0:
        return Bound(0.0, "all-tours knapsack LP")
    # Columns: x[n, pair]; rows: knapsack per (u, n), then once per target.
    n_cols = n_rounds * n_pairs
    col_round = np.repeat(np.arange(n_rounds), n_pairs)
    col_pair = np.tile(np.arange(n_pairs), n_rounds)
    knapsack = sp.csr_matrix(
        (cost[pairs_u[col_pair], pairs_i[col_pair]],
         (col_round * n_drones + pairs_u[col_pair], np.arange(n_cols))),
        shape=(n_rounds * n_drones, n_cols))
    once = sp.csr_matrix((np.ones(n_cols), (pairs_i[col_pair], np.arange(n_cols))),
                         shape=(n_targets, n_cols))
    matrix = sp.vstack([knapsack, once], format="csr")
    row_upper = np.concatenate([np.tile(capacity, n_rounds), np.ones(n_targets)])
    objective = scenario.round_weights[col_round] * scenario.values[pairs_i[col_pair]]
    value = maximise(objective, matrix, row_upper, np.ones(n_cols), time_limit)
    # Never above "everything reachable, in round 1".
    trivial = float(scenario.values[reach.any(axis=0)].sum() * scenario.round_weights[0])
    # Inflate by the LP tolerances so that round-off never makes it invalid.
    return Bound(min(value * (1 + 1e-7) + 1e-7, trivial), "all-tours knapsack LP")
