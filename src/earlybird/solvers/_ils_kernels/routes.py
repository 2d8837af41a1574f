"""Route primitives: leg lengths (straight, from a matrix, computed in wind,
or around no-fly zones on a large map), a route's legs and metres, the
cheapest insertion, inserting a target and removing a span, and the
snapshots an iteration is undone with (:func:`_save`, :func:`_restore`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload


@njit(cache=True, inline="always")
def _straight(a, b, x, y):
    """The straight leg's length between nodes a and b."""
    return math.sqrt((x[a] - x[b]) ** 2 + (y[a] - y[b]) ** 2)


def _dist(a, b, x, y, m):
    """Length of the leg from node a to node b (targets, then depots), by the
    type of ``m`` (chosen when numba compiles: :func:`_dist_impl`, no test
    per leg): None, straight; a matrix (restricted airspace, or wind on a
    small map), read; a vector (wind on a large map), the class's
    :meth:`WindCosts.kernel_params`, computed by :func:`wind_leg`; a tuple
    (zones on a large map: geometry, parameters, corner chains), computed
    by :func:`zone_leg`."""
    if m is None:
        return _straight(a, b, x, y)
    if isinstance(m, tuple):
        return zone_leg(a, b, x, y, m)
    if m.ndim == 2:
        return m[a, b]
    return wind_leg(x[b] - x[a], y[b] - y[a], m)


@overload(_dist, inline="always")
def _dist_impl(a, b, x, y, m):
    if isinstance(m, types.NoneType):
        return lambda a, b, x, y, m: _straight(a, b, x, y)
    if isinstance(m, types.BaseTuple):
        return lambda a, b, x, y, m: zone_leg(a, b, x, y, m)
    if m.ndim == 2:
        return lambda a, b, x, y, m: m[a, b]
    return lambda a, b, x, y, m: wind_leg(x[b] - x[a], y[b] - y[a], m)


@njit(cache=True, inline="always")
def _member_rate(hx, hy, p, j):
    """Member j's energy per ground metre (over the calm rate) of a leg flown
    at ground velocity (hx, hy) (``p``: :meth:`WindCosts.kernel_params`);
    inf above the drone's airspeed limit."""
    members, step, size = int(p[2]), p[3], int(p[4])
    vx, vy = hx - p[5 + j], hy - p[5 + members + j]
    airspeed = math.sqrt(vx * vx + vy * vy)
    if airspeed > p[1]:
        return np.inf
    t = airspeed / step
    k = min(int(t), size - 2)
    f = t - k
    rates = 5 + 2 * members
    return p[rates + k] * (1.0 - f) + p[rates + k + 1] * f


@njit(cache=True)
def wind_leg(dx, dy, p):
    """The straight leg (dx, dy) in wind at its worst member, in the metres
    the class's parameters ``p`` count in (:meth:`WindCosts.kernel_params`:
    energy over the drone's energy per calm metre); inf when some member
    needs an airspeed above the drone's limit."""
    length = math.sqrt(dx * dx + dy * dy)
    if length == 0.0:
        return 0.0
    hx, hy = p[0] * dx / length, p[0] * dy / length
    worst = 0.0
    for j in range(int(p[2])):
        rate = _member_rate(hx, hy, p, j)
        if rate == np.inf:
            return np.inf
        if rate > worst:
            worst = rate
    return worst * length


@njit(cache=True)
def zone_clear(a, b, x, y, g):
    """Whether the straight leg between free stops a and b surely stays in the
    free region (``g``: :meth:`CornerLegs.kernel_geometry`): shorter than
    either end's clear radius, or apart from every edge of the free region
    by more than the round-off tolerance. A segment that touches an edge or
    passes through a vertex counts as blocked (it then bends at corners: a
    real path, at least as long)."""
    clear, seg, box, start, tol = g[0], g[6], g[7], g[8], g[9]
    ax, ay, bx, by = x[a], y[a], x[b], y[b]
    dx, dy = bx - ax, by - ay
    length = math.sqrt(dx * dx + dy * dy)
    if length <= clear[a] or length <= clear[b]:
        return True
    lox, hix, loy, hiy = min(ax, bx), max(ax, bx), min(ay, by), max(ay, by)
    for r in range(box.shape[0]):
        if hix < box[r, 0] or lox > box[r, 2] or hiy < box[r, 1] or loy > box[r, 3]:
            continue
        for e in range(start[r], start[r + 1]):
            px, py, qx, qy = seg[e, 0], seg[e, 1], seg[e, 2], seg[e, 3]
            ex, ey = qx - px, qy - py
            o1 = ex * (ay - py) - ey * (ax - px)
            o2 = ex * (by - py) - ey * (bx - px)
            if (o1 > tol and o2 > tol) or (o1 < -tol and o2 < -tol):
                continue
            o3 = dx * (py - ay) - dy * (px - ax)
            o4 = dx * (qy - ay) - dy * (qx - ax)
            if (o3 > tol and o4 > tol) or (o3 < -tol and o4 < -tol):
                continue
            return False
    return True


@njit(cache=True)
def zone_ends(a, b, g):
    """The first and last corners of the bent leg a -> b, chosen as
    :meth:`CornerLegs.path` chooses them (-1, -1: no path)."""
    reach, via, dist = g[1], g[2], g[3]
    best, last = np.inf, -1
    for c in range(reach.shape[1]):
        v = via[a, c] + reach[b, c]
        if v < best:
            best, last = v, c
    if last < 0:
        return -1, -1
    best, first = np.inf, -1
    for c in range(reach.shape[1]):
        v = reach[a, c] + dist[c, last]
        if v < best:
            best, first = v, c
    return first, last


@njit(cache=True)
def _zone_add(a, b, x, y, g, p, chain, sums, sign):
    """sums[j] += sign * member j's metres of the leg a -> b around the zones
    (``chain``: each member's metres along the corner graph's shortest
    paths); a leg no member can fly adds inf whatever the sign."""
    if a == b:
        return
    clear = g[0]
    if clear[a] < 0.0 or clear[b] < 0.0:
        sums += np.inf
        return
    if zone_clear(a, b, x, y, g):
        _add_members(x[b] - x[a], y[b] - y[a], p, sums, sign)
        return
    first, last = zone_ends(a, b, g)
    if first < 0:
        sums += np.inf
        return
    cx, cy = g[4], g[5]
    _add_members(cx[first] - x[a], cy[first] - y[a], p, sums, sign)
    for j in range(int(p[2])):
        c = chain[j, first, last]
        sums[j] += np.inf if c == np.inf else sign * c
    _add_members(x[b] - cx[last], y[b] - cy[last], p, sums, sign)


@njit(cache=True)
def zone_leg(a, b, x, y, m):
    """The leg a -> b around the zones at its worst member, in the class's
    metres (``m``: geometry, :meth:`WindCosts.kernel_params`, corner chains)."""
    g, p, chain = m
    if a == b:
        return 0.0
    clear = g[0]
    if clear[a] < 0.0 or clear[b] < 0.0:
        return np.inf
    if zone_clear(a, b, x, y, g):
        return wind_leg(x[b] - x[a], y[b] - y[a], p)
    sums = np.zeros(int(p[2]))
    _zone_add(a, b, x, y, g, p, chain, sums, 1.0)
    return sums.max()


def _dist_low(a, b, x, y, m):
    """:func:`_dist`, or around zones on a large map the leg as if no zone
    were there (its straight segment's cost, what :func:`zone_leg` returns
    when the segment is clear): a cheap first price for a move, which the
    operators confirm with :func:`_dist` only when it promises a gain
    (:func:`prunes`). In still air it is a lower bound (a bent leg is
    longer); in wind nearly one."""


@overload(_dist_low, inline="always")
def _dist_low_impl(a, b, x, y, m):
    if isinstance(m, types.BaseTuple):
        return lambda a, b, x, y, m: wind_leg(x[b] - x[a], y[b] - y[a], m[1])
    return lambda a, b, x, y, m: _dist(a, b, x, y, m)


def prunes(m):
    """Whether :func:`_dist_low` differs from :func:`_dist` (zones on a large
    map), so that a move it prices must be priced again (chosen when numba
    compiles: elsewhere the operators' arithmetic is unchanged)."""


@overload(prunes, inline="always")
def _prunes_impl(m):
    if isinstance(m, types.BaseTuple):
        return lambda m: True
    return lambda m: False


def _mat(m, k):
    """Route class k's leg matrix (wind: one per drone class and forecast), or
    None for straight legs (chosen when numba compiles: :func:`_mat_impl`)."""
    return None if m is None else m[k]


@overload(_mat, inline="always")
def _mat_impl(m, k):
    if isinstance(m, types.NoneType):
        return lambda m, k: None
    if isinstance(m, types.BaseTuple):  # zones: the geometry, class k's parameters and chains
        return lambda m, k: (m[0], m[1][k], m[2][k])
    return lambda m, k: m[k]


def _computed(m):
    """Whether ``m`` is a type whose legs the kernels compute per member (a
    parameter vector, or zones on a large map)."""
    return (isinstance(m, types.Array) and m.ndim == 1) or isinstance(m, types.BaseTuple)


def _leg_add(a, b, x, y, m, sums, sign):
    """sums[j] += sign * member j's metres of the leg a -> b (chosen when
    numba compiles)."""


@overload(_leg_add, inline="always")
def _leg_add_impl(a, b, x, y, m, sums, sign):
    if isinstance(m, types.BaseTuple):
        return lambda a, b, x, y, m, sums, sign: _zone_add(a, b, x, y, m[0], m[1], m[2],
                                                            sums, sign)
    return lambda a, b, x, y, m, sums, sign: _add_members(x[b] - x[a], y[b] - y[a], m,
                                                           sums, sign)


def _members(m):
    """The member count of a class's parameters (chosen when numba compiles)."""


@overload(_members, inline="always")
def _members_impl(m):
    if isinstance(m, types.BaseTuple):
        return lambda m: int(m[1][2])
    return lambda m: int(m[2])


@njit(cache=True, inline="always")
def route_ends(d0, e0, u):
    """``dn`` of drone u's routes, (start, end): its depot's node d0 + u and
    the node its flights end at, e0 + u (its depot again when e0 = d0, or
    its landing point)."""
    return (d0 + u, e0 + u)


@njit(cache=True)
def _pn(nodes, length, r, k, dn):
    """Node at position k of route r (-1: its depot, node dn[0]; length: where
    it ends, node dn[1])."""
    if k < 0:
        return dn[0]
    if k >= length[r]:
        return dn[1]
    return nodes[r, k]


@njit(cache=True)
def route_edges(nodes, length, edge, r, x, y, m, dn):
    """Recompute edge[r, k] (the leg into position k; k = length: to where it
    ends) and return the route's length (0 for an empty route): the sum of its legs, or in wind on
    a large map (``m`` a parameter vector) its worst member's metres
    (:func:`member_metres`), which the legs' sum bounds from above."""
    if length[r] == 0:  # not flown (also when it would end elsewhere)
        edge[r, 0] = 0.0
        return 0.0
    total = 0.0
    a = dn[0]
    for k in range(length[r]):
        t = nodes[r, k]
        e = _dist(a, t, x, y, m)
        edge[r, k] = e
        total += e
        a = t
    e = _dist(a, dn[1], x, y, m)
    edge[r, length[r]] = e
    return _route_total(nodes, length, r, x, y, m, dn, total + e)


def _route_total(nodes, length, r, x, y, m, dn, legs):
    """A route's metres given the sum of its legs ``legs``: that sum, or with
    a parameter vector the worst member's (chosen when numba compiles)."""


@overload(_route_total, inline="always")
def _route_total_impl(nodes, length, r, x, y, m, dn, legs):
    if _computed(m):
        return lambda nodes, length, r, x, y, m, dn, legs: member_metres(
            nodes, length, r, x, y, m, dn)
    return lambda nodes, length, r, x, y, m, dn, legs: legs


@njit(cache=True)
def member_metres(nodes, length, r, x, y, p, dn):
    """Route r's metres under its worst member, each member's legs summed
    apart (``p``: :meth:`WindCosts.kernel_params`): the exact battery test's
    measure, at most the sum of the legs' own worst members."""
    if length[r] == 0:
        return 0.0
    sums = np.zeros(_members(p))
    a = dn[0]
    for k in range(length[r] + 1):
        b = nodes[r, k] if k < length[r] else dn[1]
        _leg_add(a, b, x, y, p, sums, 1.0)
        a = b
    return sums.max()


@njit(cache=True)
def _add_members(dx, dy, p, sums, sign):
    """sums[j] += sign * member j's metres of the straight leg (dx, dy)."""
    length = math.sqrt(dx * dx + dy * dy)
    if length == 0.0:
        return
    hx, hy = p[0] * dx / length, p[0] * dy / length
    for j in range(int(p[2])):
        rate = _member_rate(hx, hy, p, j)
        sums[j] += np.inf if rate == np.inf else sign * rate * length


def insertion_metres(nodes, length, r, p, i, x, y, m, dn, delta):
    """What inserting target i at position p of route r adds to the route's
    metres as :func:`route_edges` counts them: ``delta`` (the legs' change),
    or with a parameter vector the most any one member's metres grow, so
    that the route's count stays an upper bound of its worst member's."""


@overload(insertion_metres, inline="always")
def _insertion_metres_impl(nodes, length, r, p, i, x, y, m, dn, delta):
    if _computed(m):
        def members(nodes, length, r, p, i, x, y, m, dn, delta):
            a = _pn(nodes, length, r, p - 1, dn)
            b = _pn(nodes, length, r, p, dn)
            grow = np.zeros(_members(m))
            _leg_add(a, i, x, y, m, grow, 1.0)
            _leg_add(i, b, x, y, m, grow, 1.0)
            _leg_add(a, b, x, y, m, grow, -1.0)
            return grow.max()
        return members
    return lambda nodes, length, r, p, i, x, y, m, dn, delta: delta


def exact_metres(m):
    """Whether route metres are members' (a parameter vector: wind on a large
    map), which :func:`insertion_metres` only bounds: a route that seems
    full is then counted again (chosen when numba compiles)."""


@overload(exact_metres, inline="always")
def _exact_metres_impl(m):
    if _computed(m):
        return lambda m: True
    return lambda m: False


@njit(cache=True, inline="always")
def best_position(nodes, length, edge, r, i, x, y, m, dn):
    """Cheapest insertion position of target i in route r and its added metres.

    Inlined by numba into :func:`recreate` (``inline="always"``): it is the
    search's innermost loop, and once ``recreate`` grew (availability and
    release rounds) LLVM stopped inlining it on its own; the call, with its
    twenty arguments on the stack, made the search 20 % slower (issue 27,
    ``benchmarks/bench_search_guard.py``)."""
    best, best_p = np.inf, -1
    d_prev = _dist(dn[0], i, x, y, m)  # carried over: each node's distance to i once
    for p in range(length[r] + 1):
        b = nodes[r, p] if p < length[r] else dn[1]
        d_next = _dist(i, b, x, y, m)
        delta = d_prev + d_next - edge[r, p]
        if delta < best:
            best, best_p = delta, p
        if m is None:
            d_prev = d_next  # straight legs: b -> i is i -> b
        else:
            d_prev = _dist(b, i, x, y, m)  # a matrix may be directed (wind)
    return best, best_p


@njit(cache=True, inline="always")
def best_position_near(nodes, length, edge, r, i, x, y, m, dn, mark, stamp):
    """:func:`best_position` over the positions next to a target marked
    ``stamp`` in ``mark`` (target i's nearest neighbours) and next to the
    depot: a granular neighbourhood of positions (Toth and Vigo, INFORMS J.
    Computing 15(4), 2003). For wind on a large map, where a leg costs a
    member loop and flights are hundreds of targets long: the scan of the
    route's targets is cheap, the legs are priced at a few positions."""
    best, best_p = np.inf, -1
    n = length[r]
    for p in range(n + 1):
        if 0 < p < n and mark[nodes[r, p - 1]] != stamp and mark[nodes[r, p]] != stamp:
            continue
        a = _pn(nodes, length, r, p - 1, dn)
        b = _pn(nodes, length, r, p, dn)
        delta = _dist(a, i, x, y, m) + _dist(i, b, x, y, m) - edge[r, p]
        if delta < best:
            best, best_p = delta, p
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
    n = length[r]
    width = q - p
    bridge = _dist(a, b, x, y, m) if width < n else 0.0  # (emptied: not flown)
    rdist[r] += bridge - removed
    for k in range(p, n - width):
        nodes[r, k] = nodes[r, k + width]
    edge[r, p] = bridge
    for k in range(p + 1, n - width + 1):
        edge[r, k] = edge[r, k + width]
    length[r] = n - width
    rdist[r] = _route_total(nodes, length, r, x, y, m, dn, rdist[r])  # (wind: counted again)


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
