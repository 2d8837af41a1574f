"""Route primitives: leg lengths (straight or from a matrix), a route's legs
and metres, the cheapest insertion, inserting a target and removing a span,
and the snapshots an iteration is undone with (:func:`_save`, :func:`_restore`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload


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
