"""Intra-route local search: 2-opt and Or-opt (segments of 1-3 targets, both
orientations); directed legs (wind) priced both ways. In wind on a large map
a polish that would raise the route's worst member's metres is undone."""

from __future__ import annotations

from numba import njit

from earlybird.solvers._ils_kernels.routes import (
    _dist,
    _dist_low,
    _pn,
    exact_metres,
    prunes,
    route_edges,
)


@njit(cache=True)
def two_opt(nodes, length, rdist, edge, r, x, y, m, dn, eps):
    """First-improvement 2-opt on route r (depot fixed at both ends); a move must
    gain more than ``eps``, so the loop ends. With a leg matrix (airspace,
    wind) legs may be directed: the reversed segment's own legs are priced
    both ways (``inner`` and ``outer``, carried along j). Around zones on a
    large map a move's two new legs are first priced as if no zone were
    there (:func:`_dist_low`), and again exactly only when that gains."""
    n = length[r]
    before, keep = rdist[r], _kept(nodes, length, r, m)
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
                d_ac, d_be = _dist_low(a, c, x, y, m), _dist_low(b, e, x, y, m)
                delta = d_ac + d_be - d_ab - _dist(c, e, x, y, m)
                if m is not None:
                    p = _pn(nodes, length, r, j - 1, dn)
                    fwd += _dist(p, c, x, y, m)
                    rev += _dist(c, p, x, y, m)
                    delta += rev - fwd
                if delta < -eps and prunes(m):  # confirmed with the legs around the zones
                    delta += _dist(a, c, x, y, m) + _dist(b, e, x, y, m) - d_ac - d_be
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
    _undo_if_heavier(nodes, length, rdist, edge, r, x, y, m, dn, before, keep)


@njit(cache=True)
def or_opt(nodes, length, rdist, edge, r, x, y, m, dn, eps):
    """Move segments of 1-3 targets elsewhere in route r, both orientations."""
    before, keep = rdist[r], _kept(nodes, length, r, m)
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
                    d_cf, d_le = _dist_low(c, f, x, y, m), _dist_low(la, e, x, y, m)
                    d_cl, d_fe = _dist_low(c, la, x, y, m), _dist_low(f, e, x, y, m)
                    plain = d_cf + d_le - base - gain
                    flip = d_cl + d_fe - base - gain + turn
                    if prunes(m):  # confirmed with the legs around the zones
                        if plain < best:
                            plain += _dist(c, f, x, y, m) + _dist(la, e, x, y, m) - d_cf - d_le
                        if flip < best:
                            flip += _dist(c, la, x, y, m) + _dist(f, e, x, y, m) - d_cl - d_fe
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
    _undo_if_heavier(nodes, length, rdist, edge, r, x, y, m, dn, before, keep)


@njit(cache=True)
def _kept(nodes, length, r, m):
    """Route r's targets, kept to undo a polish (wind on a large map); else none."""
    if exact_metres(m):
        return nodes[r, : length[r]].copy()
    return nodes[r, :0].copy()


@njit(cache=True)
def _undo_if_heavier(nodes, length, rdist, edge, r, x, y, m, dn, before, keep):
    """Wind on a large map: the moves shorten the sum of the legs' worst
    members, which may lengthen one member's own metres; when the polished
    route counts more than ``before`` (its count before, which fitted), it
    is put back as it was (``keep``)."""
    if exact_metres(m) and rdist[r] > before:
        for k in range(length[r]):
            nodes[r, k] = keep[k]
        rdist[r] = route_edges(nodes, length, edge, r, x, y, m, dn)
