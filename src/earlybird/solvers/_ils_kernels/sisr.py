"""Ruin and recreate (SISR-style) with simulated annealing: :func:`search`
runs a stretch of iterations on a state, keeping the best."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from earlybird.solvers._ils_kernels.operators import or_opt, two_opt
from earlybird.solvers._ils_kernels.repair import recreate
from earlybird.solvers._ils_kernels.routes import (
    _mat,
    _restore,
    _save,
    remove_span,
    route_ends,
)
from earlybird.solvers._ils_kernels.scoring import objective


@njit(cache=True, nogil=True)  # (restarts run in threads: ils.solve_ils's workers)
def search(s, best, p, q, best_w, best_e):
    """Iterations ``q.it_from .. q.it_to - 1`` of ruin and recreate.

    SISR-style (Christiaens and Vanden Berghe, Transportation Science 54(2),
    2020): remove strings of consecutive targets from routes near a random
    seed, reinsert them and the seed's unvisited neighbours greedily (in one
    of four orders, with blinks), 2-opt the routes touched, accept by
    simulated annealing on W(N) - energy_price * energy, cooling over
    ``q.period`` iterations. ``s``
    (:class:`Routes`) is modified in place; ``best`` holds the best state, best
    by W(N) and then by least energy. Returns the best (W, energy).
    """
    return _search(
        s.nodes,
        s.length,
        s.rdist,
        s.rhover,
        s.where,
        s.edge,
        best.nodes,
        best.length,
        best.rdist,
        best.rhover,
        best.where,
        p.x,
        p.y,
        p.matrix,
        p.route_key,
        p.depot0,
        p.end0,
        p.hover_s,
        p.values,
        p.hover_cost,
        p.distance_cost,
        p.route_cap,
        p.release,
        p.n_rounds,
        p.weights,
        p.neighbours,
        p.eps,
        q.it_from,
        q.it_to,
        q.period,
        q.seed,
        q.energy_price,
        q.t_start,
        q.t_end,
        best_w,
        best_e,
        q.max_strings,
        q.max_string_len,
        q.polish,
        q.granular,
    )


@njit(cache=True, nogil=True)
def _search(
    nodes,
    length,
    rdist,
    rhover,
    where,
    edge,
    b_nodes,
    b_length,
    b_rdist,
    b_rhover,
    b_where,
    x,
    y,
    m,
    route_key,
    d0,
    e0,
    hover_s,
    values,
    hover_cost,
    distance_cost,
    route_cap,
    release,
    n_rounds,
    weights,
    neighbours,
    eps,
    it_from,
    it_to,
    total,
    seed,
    energy_price,
    t_start,
    t_end,
    best_w,
    best_e,
    max_strings,
    max_string_len,
    polish,
    granular,
):
    """Iterations ``it_from .. it_to - 1`` of ruin and recreate (cooling period ``total``),
    on the arrays of :func:`search`'s bundles (hot helpers take arrays: passing
    the bundles to every small call costs half the speed).

    SISR-style (Christiaens and Vanden Berghe, Transportation Science 54(2),
    2020): remove strings of consecutive targets from routes near a random
    seed, reinsert them and the seed's unvisited neighbours greedily (with
    blinks), 2-opt the routes touched, accept by simulated annealing on
    W(N) - energy_price * energy. The state is modified in place; ``b_*``
    holds the best state, best by W(N) and then by least energy. Returns
    the best (W, energy).
    """
    np.random.seed(seed + it_from)
    n_routes, cap = nodes.shape
    n_targets = d0
    s_nodes = np.empty_like(nodes)
    s_edge = np.empty_like(edge)
    s_length, s_rdist, s_rhover = length.copy(), rdist.copy(), rhover.copy()
    saved = np.zeros(n_routes, dtype=np.bool_)
    saved_list = np.empty(n_routes, dtype=np.int64)
    touched = np.zeros(n_routes, dtype=np.bool_)
    removed = np.empty(n_targets + neighbours.shape[1], dtype=np.int64)
    cur_w, cur_e = objective(
        length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost
    )
    current = cur_w - energy_price * cur_e
    for it in range(it_from, it_to):
        # Geometric cooling over a fixed period, then reheating: the schedule
        # depends on the iteration alone, so a longer run extends a shorter one.
        temperature = t_start * (t_end / t_start) ** ((it % total) / max(1, total - 1))
        n_saved = 0
        touched[:] = False
        # ruin: strings near a random seed target
        seed_t = np.random.randint(n_targets)
        n_removed = 0
        strings = np.random.randint(1, max_strings + 1)
        ruined = 0
        for k in range(neighbours.shape[1]):
            if ruined >= strings:
                break
            t = neighbours[seed_t, k]
            r = where[t]
            if r < 0 or touched[r]:
                continue
            touched[r] = True
            n_saved = _save(
                r,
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
            ruined += 1
            size = np.random.randint(1, min(max_string_len, length[r]) + 1)
            pos = 0
            for q in range(length[r]):
                if nodes[r, q] == t:
                    pos = q
                    break
            start = max(0, pos - np.random.randint(0, size))
            stop = min(start + size, length[r])
            for q in range(start, stop):
                removed[n_removed] = nodes[r, q]
                n_removed += 1
            u = r // n_rounds
            remove_span(
                nodes,
                length,
                rdist,
                rhover,
                where,
                edge,
                r,
                start,
                stop,
                x,
                y,
                _mat(m, route_key[r]),
                route_ends(d0, e0, u),
                hover_s,
            )
        # recreate: the removed targets and the seed's unvisited neighbours
        extra = 0
        for k in range(neighbours.shape[1]):
            t = neighbours[seed_t, k]
            if where[t] < 0:
                removed[n_removed + extra] = t
                extra += 1
        order = removed[: n_removed + extra].copy()
        mode = np.random.randint(4)
        if mode == 0:
            np.random.shuffle(order)
        elif mode == 1:  # most valuable first
            keys = -values[order] + 1e-9 * np.random.random(order.shape[0])
            order = order[np.argsort(keys)]
        elif mode == 3:  # most value per energy of a detour to the nearest target flown
            # (drone 0's energy coefficients: an order, not a price)
            keys = np.empty(order.shape[0])
            for k in range(order.shape[0]):
                t = order[k]
                near = math.hypot(x[t] - x[d0], y[t] - y[d0])
                for j in range(neighbours.shape[1]):
                    v = neighbours[t, j]
                    if where[v] >= 0:
                        near = math.hypot(x[t] - x[v], y[t] - y[v])
                        break
                cost = hover_cost[0] * hover_s[t] + distance_cost[0] * 2.0 * near
                keys[k] = -values[t] / max(cost, 1e-12) + 1e-9 * np.random.random()
            order = order[np.argsort(keys)]
        # mode 2: the seed's neighbour order (closest first) as collected
        n_saved = recreate(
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
            0.01,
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
        )
        cand_w, cand_e = objective(
            length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost
        )
        if polish or cand_w > best_w + 1e-9:
            # hover_cost contender for the best: polish the flights it changed (2-opt only
            # shortens them, so it stays acceptable).
            for j in range(n_saved):
                r = saved_list[j]
                if length[r] > 2:
                    u = r // n_rounds
                    two_opt(
                        nodes,
                        length,
                        rdist,
                        edge,
                        r,
                        x,
                        y,
                        _mat(m, route_key[r]),
                        route_ends(d0, e0, u),
                        eps,
                    )
                    if polish:
                        or_opt(
                            nodes,
                            length,
                            rdist,
                            edge,
                            r,
                            x,
                            y,
                            _mat(m, route_key[r]),
                            route_ends(d0, e0, u),
                            eps,
                        )
            cand_w, cand_e = objective(
                length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost
            )
        candidate = cand_w - energy_price * cand_e
        accept = candidate >= current
        if not accept:
            accept = np.random.random() < math.exp((candidate - current) / max(temperature, 1e-12))
        if accept:
            current = candidate
            if cand_w > best_w + 1e-9 or (cand_w > best_w - 1e-9 and cand_e < best_e - 1e-9):
                best_w, best_e = cand_w, cand_e
                for r in range(n_routes):
                    n = length[r]
                    b_length[r] = n
                    b_rdist[r] = rdist[r]
                    b_rhover[r] = rhover[r]
                    for k in range(n):
                        b_nodes[r, k] = nodes[r, k]
                b_where[:] = where
        else:
            for t in order:
                where[t] = -1
            _restore(
                saved_list,
                n_saved,
                nodes,
                length,
                rdist,
                rhover,
                where,
                edge,
                s_nodes,
                s_length,
                s_rdist,
                s_rhover,
                s_edge,
            )
        for j in range(n_saved):
            saved[saved_list[j]] = False
    return best_w, best_e
