"""Recreate: reinsert removed targets where they earn most (with blinks),
within each route's battery and availability."""

from __future__ import annotations

import numpy as np
from numba import njit

from earlybird.solvers._ils_kernels.routes import (
    _mat,
    _save,
    best_position,
    best_position_near,
    exact_metres,
    insert_at,
    insertion_metres,
    route_edges,
    route_ends,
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
    e0,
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
    round, are tried (a granular neighbourhood); otherwise every flight.

    In wind on a large map (``m`` parameter vectors) positions are granular
    too (next to the target's neighbours: :func:`best_position_near`), and
    the battery test counts each member's metres apart
    (:func:`insertion_metres`): the exact test, not the sum of the legs'
    worst members."""
    n_routes = length.shape[0]
    n_drones = n_routes // n_rounds
    candidate = np.zeros(n_routes, dtype=np.bool_)
    counted = np.zeros(n_routes, dtype=np.bool_)  # metres counted again since the last insertion
    mark = np.zeros(where.shape[0] if granular > 0 else 0, dtype=np.int64)  # i's neighbours
    for idx in range(order.shape[0]):
        i = order[idx]
        if where[i] >= 0:
            continue
        if granular > 0:
            candidate[:] = False
            for k in range(min(granular, neighbours.shape[1])):
                mark[neighbours[i, k]] = idx + 1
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
            if length[r] + 1 >= nodes.shape[1]:
                continue  # full (ils.route_capacity: never, by its proof)
            u = r // n_rounds
            mr = _mat(m, route_key[r])
            if w == best_w and hover_cost[u] * hover_s[i] >= best_e:
                continue  # cannot beat the best found
            slack = (
                route_cap[r]
                - hover_cost[u] * (rhover[r] + hover_s[i])
                - distance_cost[u] * rdist[r]
            )
            if slack < 0.0 and not exact_metres(mr):
                continue  # no room for the hover alone
            if exact_metres(mr) and granular > 0:
                delta, p = best_position_near(nodes, length, edge, r, i, x, y, mr,
                                              route_ends(d0, e0, u),
                                              mark, idx + 1)
            else:
                delta, p = best_position(nodes, length, edge, r, i, x, y, mr, route_ends(d0, e0, u))
            grow = insertion_metres(nodes, length, r, p, i, x, y, mr, route_ends(d0, e0, u),
                                    delta)
            if distance_cost[u] * grow > slack:
                if not exact_metres(mr) or counted[r]:
                    continue
                # wind on a large map: the route's metres are an upper bound
                # that insertions loosen; count them again before giving up
                rdist[r] = route_edges(nodes, length, edge, r, x, y, mr,
                                       route_ends(d0, e0, u))
                counted[r] = True
                slack = (route_cap[r] - hover_cost[u] * (rhover[r] + hover_s[i])
                         - distance_cost[u] * rdist[r])
                if distance_cost[u] * grow > slack:
                    continue
            added = hover_cost[u] * hover_s[i] + distance_cost[u] * grow
            if w > best_w or added < best_e:
                best_w, best_e, best_r, best_p, best_delta = w, added, r, p, grow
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
                route_ends(d0, e0, u),
            )
            touched[best_r] = True
            counted[best_r] = False
    return n_saved
