"""A start: the given flights polished by 2-opt and Or-opt, then every target
not yet flown inserted (:func:`build_start`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from earlybird.solvers._ils_kernels.bundles import OR_OPT_MAX
from earlybird.solvers._ils_kernels.operators import or_opt, two_opt
from earlybird.solvers._ils_kernels.repair import recreate
from earlybird.solvers._ils_kernels.routes import (
    _mat,
    route_edges,
    route_ends,
)
from earlybird.solvers._ils_kernels.scoring import objective


@njit(cache=True)
def build_start(s, p, near, granular):
    """Polish the flights already in ``s`` (2-opt, Or-opt), insert every target
    not yet flown (most valuable first, then nearest to a depot, ``near``), and
    return the state's (W(N), energy). ``granular`` > 0: each insertion tries
    only the flights of the target's nearest neighbours (:func:`recreate`).
    One compiled entry point, so that a run loads few functions from numba's
    cache."""
    nodes, length, rdist, rhover, where, edge = (
        s.nodes,
        s.length,
        s.rdist,
        s.rhover,
        s.where,
        s.edge,
    )
    x, y, m, route_key, d0, e0 = p.x, p.y, p.matrix, p.route_key, p.depot0, p.end0
    hover_s, values, hover_cost, distance_cost = p.hover_s, p.values, p.hover_cost, p.distance_cost
    route_cap, release, n_rounds = p.route_cap, p.release, p.n_rounds
    weights, eps = p.weights, p.eps
    n_routes = length.shape[0]
    for r in range(n_routes):
        u = r // n_rounds
        mr = _mat(m, route_key[r])
        dn = route_ends(d0, e0, u)
        rdist[r] = route_edges(nodes, length, edge, r, x, y, mr, dn)
        total = 0.0
        for k in range(length[r]):
            total += hover_s[nodes[r, k]]
        rhover[r] = total
        if length[r] > 2:
            two_opt(nodes, length, rdist, edge, r, x, y, mr, dn, eps)
            if length[r] <= OR_OPT_MAX:  # O(L^2) a move: minutes on 450-target flights
                or_opt(
                    nodes, length, rdist, edge, r, x, y, mr, dn, eps
                )
    left = np.flatnonzero(where < 0)
    by_near = left[np.argsort(near[left], kind="mergesort")]
    order = by_near[np.argsort(-values[by_near], kind="mergesort")]
    saved = np.zeros(n_routes, dtype=np.bool_)
    recreate(
        order,
        nodes,
        length,
        rdist,
        rhover,
        where,
        edge,
        x,
        y,
        m,
        route_key,
        d0,
        e0,
        hover_s,
        hover_cost,
        distance_cost,
        route_cap,
        release,
        n_rounds,
        weights,
        0.0,
        np.zeros(n_routes, dtype=np.bool_),
        saved,
        np.empty(n_routes, np.int64),
        0,
        np.empty_like(nodes),
        length.copy(),
        rdist.copy(),
        rhover.copy(),
        np.empty_like(edge),
        p.neighbours,
        granular,
    )
    return objective(
        length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost
    )
