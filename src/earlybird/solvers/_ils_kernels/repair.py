"""Recreate: reinsert removed targets where they earn most (with blinks),
within each route's battery and availability."""

from __future__ import annotations

import numpy as np
from numba import njit

from earlybird.solvers._ils_kernels.routes import (
    _mat,
    _save,
    best_position,
    insert_at,
)


@njit(cache=True)
def recreate(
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
    hover_s,
    hover_cost,
    distance_cost,
    route_cap,
    release,
    n_rounds,
    weights,
    blink,
    touched,
    saved,
    saved_list,
    n_saved,
    s_nodes,
    s_length,
    s_rdist,
    s_rhover,
    s_edge,
    neighbours,
    granular,
):
    """Insert each target of ``order`` where it earns the most: the earliest
    round (highest weight) with a feasible position, then the least added
    energy. With ``granular`` > 0 only the flights holding one of the
    target's ``granular`` nearest neighbours, and each drone's first empty
    round, are tried (a granular neighbourhood); otherwise every flight."""
    n_routes = length.shape[0]
    n_drones = n_routes // n_rounds
    candidate = np.zeros(n_routes, dtype=np.bool_)
    for idx in range(order.shape[0]):
        i = order[idx]
        if where[i] >= 0:
            continue
        if granular > 0:
            candidate[:] = False
            for k in range(min(granular, neighbours.shape[1])):
                r = where[neighbours[i, k]]
                if r >= 0:
                    candidate[r] = True
            for u in range(n_drones):
                for n in range(n_rounds):
                    r = u * n_rounds + n
                    if length[r] == 0:
                        candidate[r] = True
                        break
        best_w, best_e, best_r, best_p, best_delta = 0.0, np.inf, -1, -1, 0.0
        for r in range(n_routes):
            if granular > 0 and not candidate[r]:
                continue
            w = weights[r % n_rounds]
            if w <= 0.0 or w < best_w:
                continue
            if blink > 0.0 and np.random.random() < blink:
                continue
            if r % n_rounds < release[i]:
                continue  # not known yet in that round (a mission in progress)
            u = r // n_rounds
            slack = (
                route_cap[r]
                - hover_cost[u] * (rhover[r] + hover_s[i])
                - distance_cost[u] * rdist[r]
            )
            if slack < 0.0 or (w == best_w and hover_cost[u] * hover_s[i] >= best_e):
                continue  # no room for the hover alone, or cannot beat the best found
            delta, p = best_position(
                nodes, length, edge, r, i, x, y, _mat(m, route_key[r]), d0 + u
            )
            if distance_cost[u] * delta > slack:
                continue
            added = hover_cost[u] * hover_s[i] + distance_cost[u] * delta
            if w > best_w or added < best_e:
                best_w, best_e, best_r, best_p, best_delta = w, added, r, p, delta
        if best_r >= 0:
            n_saved = _save(
                best_r,
                saved,
                saved_list,
                n_saved,
                nodes,
                length,
                rdist,
                rhover,
                edge,
                s_nodes,
                s_length,
                s_rdist,
                s_rhover,
                s_edge,
            )
            u = best_r // n_rounds
            insert_at(
                nodes,
                length,
                rdist,
                rhover,
                where,
                edge,
                best_r,
                best_p,
                i,
                best_delta,
                hover_s,
                x,
                y,
                _mat(m, route_key[best_r]),
                d0 + u,
            )
            touched[best_r] = True
    return n_saved
