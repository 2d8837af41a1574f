"""Compiled kernels of the ``ils`` solver (numba).

Three bundles (named tuples, which numba compiles field by field):

:class:`Routes`, the search state: one route per (drone u, round n),
r = u * N + n, stored as ``nodes[r, :length[r]]`` (target indices in
visiting order, depot implicit at both ends), with its metres ``rdist[r]``
and hover seconds ``rhover[r]``; ``where[i]`` is the route of target i or -1;
``edge[r, k]`` is the leg into position k (k = length: back to the depot).

:class:`Problem`, the fixed data: node coordinates ``x``, ``y`` (targets,
then depots from node ``depot0`` on), the leg-length ``matrix`` over those
nodes when the scenario has restricted airspace (an empty one: straight
lines), hovers, values, the energy model's linear form (energy of route
r = ``hover_cost[u] * rhover[r] + distance_cost[u] * rdist[r]``), each route's
battery ``route_cap`` (-1: the drone is not available in that round), each
target's first round ``release`` (0-based; a mission in progress),
weights, neighbour lists and ``eps``, the smallest gain that counts
(relative to the extent of the points).

:class:`SearchParams`, what one call of :func:`search` runs.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from earlybird.engines.numba_cache import seed_user_cache

OR_OPT_MAX = 200
"""Or-opt polishes a start's flights up to this many targets (2-opt all of them)."""

Routes = namedtuple("Routes", ["nodes", "length", "rdist", "rhover", "where", "edge"])
Problem = namedtuple(
    "Problem",
    [
        "x",
        "y",
        "matrix",
        "route_key",
        "depot0",
        "hover_s",
        "values",
        "hover_cost",
        "distance_cost",
        "route_cap",
        "release",
        "n_rounds",
        "weights",
        "neighbours",
        "eps",
    ],
)
SearchParams = namedtuple(
    "SearchParams",
    [
        "it_from",
        "it_to",
        "period",
        "seed",
        "energy_price",
        "t_start",
        "t_end",
        "max_strings",
        "max_string_len",
        "polish",
        "granular",
    ],
)


@njit(cache=True)
def _dist(a, b, x, y, m):
    """Length of the leg between nodes a and b (targets, then depots): the
    scenario's matrix when it has one (restricted airspace), else straight."""
    if m is None:  # decided when numba compiles: two variants, no test per leg
        return math.sqrt((x[a] - x[b]) ** 2 + (y[a] - y[b]) ** 2)
    return m[a, b]


def _mat(m, k):
    """Route class k's leg matrix (wind: one per drone class and forecast), or
    None for straight legs (chosen when numba compiles: :func:`_mat_impl`)."""
    return None if m is None else m[k]


@overload(_mat, inline="always")
def _mat_impl(m, k):
    if isinstance(m, types.NoneType):
        return lambda m, k: None
    return lambda m, k: m[k]


@njit(cache=True)
def _pn(nodes, length, r, k, dn):
    """Node at position k of route r (-1 and length: its depot, node dn)."""
    if k < 0 or k >= length[r]:
        return dn
    return nodes[r, k]


@njit(cache=True)
def route_edges(nodes, length, edge, r, x, y, m, dn):
    """Recompute edge[r, k] (the leg into position k; k = length: back to the
    depot) and return the route's length."""
    total = 0.0
    a = dn
    for k in range(length[r]):
        t = nodes[r, k]
        e = _dist(a, t, x, y, m)
        edge[r, k] = e
        total += e
        a = t
    e = _dist(a, dn, x, y, m)
    edge[r, length[r]] = e
    return total + e


@njit(cache=True, inline="always")
def best_position(nodes, length, edge, r, i, x, y, m, dn):
    """Cheapest insertion position of target i in route r and its added metres.

    Inlined by numba into :func:`recreate` (``inline="always"``): it is the
    search's innermost loop, and once ``recreate`` grew (availability and
    release rounds) LLVM stopped inlining it on its own; the call, with its
    twenty arguments on the stack, made the search 20 % slower (issue 27,
    ``benchmarks/bench_search_guard.py``)."""
    best, best_p = np.inf, -1
    d_prev = _dist(dn, i, x, y, m)  # carried over: each node's distance to i once
    for p in range(length[r] + 1):
        b = nodes[r, p] if p < length[r] else dn
        d_next = _dist(i, b, x, y, m)
        delta = d_prev + d_next - edge[r, p]
        if delta < best:
            best, best_p = delta, p
        if m is None:
            d_prev = d_next  # straight legs: b -> i is i -> b
        else:
            d_prev = _dist(b, i, x, y, m)  # a matrix may be directed (wind)
    return best, best_p


@njit(cache=True)
def insert_at(nodes, length, rdist, rhover, where, edge, r, p, i, delta, hover_s, x, y, m, dn):
    n = length[r]
    a = _pn(nodes, length, r, p - 1, dn)
    b = _pn(nodes, length, r, p, dn)
    for k in range(n, p, -1):
        nodes[r, k] = nodes[r, k - 1]
    for k in range(n + 1, p + 1, -1):
        edge[r, k] = edge[r, k - 1]
    nodes[r, p] = i
    edge[r, p] = _dist(a, i, x, y, m)
    edge[r, p + 1] = _dist(i, b, x, y, m)
    length[r] = n + 1
    rdist[r] += delta
    rhover[r] += hover_s[i]
    where[i] = r


@njit(cache=True)
def remove_span(nodes, length, rdist, rhover, where, edge, r, p, q, x, y, m, dn, hover_s):
    """Remove positions p..q-1 of route r (the route then shortcuts them)."""
    a = _pn(nodes, length, r, p - 1, dn)
    b = _pn(nodes, length, r, q, dn)
    removed = 0.0
    for k in range(p, q + 1):
        removed += edge[r, k]
    for k in range(p, q):
        t = nodes[r, k]
        rhover[r] -= hover_s[t]
        where[t] = -1
    bridge = _dist(a, b, x, y, m)
    rdist[r] += bridge - removed
    n = length[r]
    width = q - p
    for k in range(p, n - width):
        nodes[r, k] = nodes[r, k + width]
    edge[r, p] = bridge
    for k in range(p + 1, n - width + 1):
        edge[r, k] = edge[r, k + width]
    length[r] = n - width


@njit(cache=True)
def two_opt(nodes, length, rdist, edge, r, x, y, m, dn, eps):
    """First-improvement 2-opt on route r (depot fixed at both ends); a move must
    gain more than ``eps``, so the loop ends. With a leg matrix (airspace,
    wind) legs may be directed: the reversed segment's own legs are priced
    both ways (``inner`` and ``outer``, carried along j)."""
    n = length[r]
    improved = True
    while improved:
        improved = False
        for i in range(-1, n - 1):
            a = _pn(nodes, length, r, i, dn)
            b = _pn(nodes, length, r, i + 1, dn)
            d_ab = _dist(a, b, x, y, m)
            fwd, rev = 0.0, 0.0  # segment i+1..j flown forwards, backwards
            for j in range(i + 2, n):
                c = _pn(nodes, length, r, j, dn)
                e = _pn(nodes, length, r, j + 1, dn)
                delta = _dist(a, c, x, y, m) + _dist(b, e, x, y, m) - d_ab - _dist(c, e, x, y, m)
                if m is not None:
                    p = _pn(nodes, length, r, j - 1, dn)
                    fwd += _dist(p, c, x, y, m)
                    rev += _dist(c, p, x, y, m)
                    delta += rev - fwd
                if delta < -eps:
                    lo, hi = i + 1, j
                    while lo < hi:
                        tmp = nodes[r, lo]
                        nodes[r, lo] = nodes[r, hi]
                        nodes[r, hi] = tmp
                        lo += 1
                        hi -= 1
                    rdist[r] += delta
                    improved = True
                    b = _pn(nodes, length, r, i + 1, dn)
                    d_ab = _dist(a, b, x, y, m)
                    fwd, rev = rev, fwd
    rdist[r] = route_edges(nodes, length, edge, r, x, y, m, dn)


@njit(cache=True)
def or_opt(nodes, length, rdist, edge, r, x, y, m, dn, eps):
    """Move segments of 1-3 targets elsewhere in route r, both orientations."""
    improved = True
    while improved:
        improved = False
        n = length[r]
        for seg in range(1, 4):
            if improved:
                break
            for p in range(0, n - seg + 1):
                q = p + seg - 1
                a = _pn(nodes, length, r, p - 1, dn)
                f = _pn(nodes, length, r, p, dn)
                la = _pn(nodes, length, r, q, dn)
                b = _pn(nodes, length, r, q + 1, dn)
                gain = _dist(a, f, x, y, m) + _dist(la, b, x, y, m) - _dist(a, b, x, y, m)
                if gain <= eps:
                    continue
                best, best_k, best_flip = -eps, -2, False
                turn = 0.0  # a flipped segment's own legs, backwards minus forwards
                if m is not None:
                    for k in range(p, q):
                        g, h = nodes[r, k], nodes[r, k + 1]
                        turn += _dist(h, g, x, y, m) - _dist(g, h, x, y, m)
                for k in range(-1, n):
                    if k >= p - 1 and k <= q:
                        continue
                    c = _pn(nodes, length, r, k, dn)
                    e = _pn(nodes, length, r, k + 1, dn)
                    base = _dist(c, e, x, y, m)
                    plain = _dist(c, f, x, y, m) + _dist(la, e, x, y, m) - base - gain
                    flip = _dist(c, la, x, y, m) + _dist(f, e, x, y, m) - base - gain + turn
                    if plain < best:
                        best, best_k, best_flip = plain, k, False
                    if flip < best:
                        best, best_k, best_flip = flip, k, True
                if best_k == -2:
                    continue
                segment = nodes[r, p : q + 1].copy()
                if best_flip:
                    segment = segment[::-1].copy()
                # remove, then insert after position best_k (in the old numbering)
                for k in range(p, n - seg):
                    nodes[r, k] = nodes[r, k + seg]
                at = best_k + 1 if best_k < p else best_k + 1 - seg
                for k in range(n - 1, at + seg - 1, -1):
                    nodes[r, k] = nodes[r, k - seg]
                for k in range(seg):
                    nodes[r, at + k] = segment[k]
                rdist[r] += best
                improved = True
                break
    rdist[r] = route_edges(nodes, length, edge, r, x, y, m, dn)


@njit(cache=True)
def objective(length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost):
    """(W(N), total energy) of the state."""
    covered, energy = 0.0, 0.0
    for r in range(length.shape[0]):
        u = r // n_rounds
        w = weights[r % n_rounds]
        for k in range(length[r]):
            covered += values[nodes[r, k]] * w
        if length[r] > 0:
            energy += hover_cost[u] * rhover[r] + distance_cost[u] * rdist[r]
    return covered, energy


@njit(cache=True)
def _save(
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
):
    if saved[r]:
        return n_saved
    saved[r] = True
    saved_list[n_saved] = r
    n = length[r]
    s_length[r] = n
    s_rdist[r] = rdist[r]
    s_rhover[r] = rhover[r]
    for k in range(n):
        s_nodes[r, k] = nodes[r, k]
    for k in range(n + 1):
        s_edge[r, k] = edge[r, k]
    return n_saved + 1


@njit(cache=True)
def _restore(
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
):
    """Undo an iteration: the routes :func:`_save` kept, back in place, ``where`` with them."""
    for j in range(n_saved):
        r = saved_list[j]
        n = s_length[r]
        length[r] = n
        rdist[r] = s_rdist[r]
        rhover[r] = s_rhover[r]
        for k in range(n):
            nodes[r, k] = s_nodes[r, k]
            where[nodes[r, k]] = r
        for k in range(n + 1):
            edge[r, k] = s_edge[r, k]


@njit(cache=True)
def search(s, best, p, q, best_w, best_e):
    """Iterations ``q.it_from .. q.it_to - 1`` of ruin and recreate.

    SISR-style (Christiaens and Vanden Berghe, Transportation Science 54(2),
    2020): remove strings of consecutive targets from routes near a random
    seed, reinsert them and the seed's unvisited neighbours greedily (with
    blinks), 2-opt the routes touched, accept by simulated annealing on
    W(N) - energy_price * energy, cooling over ``q.period`` iterations. ``s``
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


@njit(cache=True)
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
                d0 + u,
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
        mode = np.random.randint(3)
        if mode == 0:
            np.random.shuffle(order)
        elif mode == 1:  # most valuable first
            keys = -values[order] + 1e-9 * np.random.random(order.shape[0])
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
                        d0 + u,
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
                            d0 + u,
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


@njit(cache=True)
def build_start(s, p, near):
    """Polish the flights already in ``s`` (2-opt, Or-opt), insert every target
    not yet flown (most valuable first, then nearest to a depot, ``near``), and
    return the state's (W(N), energy). One compiled entry point, so that a run
    loads few functions from numba's cache."""
    nodes, length, rdist, rhover, where, edge = (
        s.nodes,
        s.length,
        s.rdist,
        s.rhover,
        s.where,
        s.edge,
    )
    x, y, m, route_key, d0 = p.x, p.y, p.matrix, p.route_key, p.depot0
    hover_s, values, hover_cost, distance_cost = p.hover_s, p.values, p.hover_cost, p.distance_cost
    route_cap, release, n_rounds = p.route_cap, p.release, p.n_rounds
    weights, eps = p.weights, p.eps
    n_routes = length.shape[0]
    for r in range(n_routes):
        u = r // n_rounds
        mr = _mat(m, route_key[r])
        rdist[r] = route_edges(nodes, length, edge, r, x, y, mr, d0 + u)
        total = 0.0
        for k in range(length[r]):
            total += hover_s[nodes[r, k]]
        rhover[r] = total
        if length[r] > 2:
            two_opt(nodes, length, rdist, edge, r, x, y, mr, d0 + u, eps)
            if length[r] <= OR_OPT_MAX:  # O(L^2) a move: minutes on 450-target flights
                or_opt(
                    nodes, length, rdist, edge, r, x, y, mr, d0 + u, eps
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
        np.zeros((1, 1), np.int64),
        0,
    )
    return objective(
        length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost
    )


# Last, once every type its index names exists (numba loads the cache at the
# first call): a read-only installation gets its kernels from the wheel.
seed_user_cache(__file__)
