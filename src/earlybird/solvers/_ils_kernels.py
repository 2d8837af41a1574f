"""Compiled kernels of the ``ils`` solver (numba).

Three bundles (named tuples, which numba compiles field by field):

:class:`Routes`, the search state: one route per (drone u, round n),
r = u * N + n, stored as ``nodes[r, :length[r]]`` (target indices in
visiting order, depot implicit at both ends), with its metres ``rdist[r]``
and hover seconds ``rhover[r]``; ``where[i]`` is the route of target i or -1;
``edge[r, k]`` is the leg into position k (k = length: back to the depot).

:class:`Problem`, the fixed data: coordinates, hovers, values, the energy
model's linear form (energy of route r = ``hover_cost[u] * rhover[r] +
distance_cost[u] * rdist[r]``), batteries, weights, neighbour lists and
``eps``, the smallest gain that counts (relative to the extent of the points).

:class:`SearchParams`, what one call of :func:`search` runs.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

Routes = namedtuple("Routes", ["nodes", "length", "rdist", "rhover", "where", "edge"])
Problem = namedtuple("Problem", [
    "target_x", "target_y", "depot_x", "depot_y", "hover_s", "values", "hover_cost",
    "distance_cost", "battery", "n_rounds", "weights", "neighbours", "eps"])
SearchParams = namedtuple("SearchParams", [
    "it_from", "it_to", "period", "seed", "energy_price", "t_start", "t_end", "max_strings",
    "max_string_len", "polish", "granular"])


@njit(cache=True)
def _d(x1: float, y1: float, x2: float, y2: float) -> float:
    return math.sqrt((x1 - x2) ** 2 + (y1 - y2) ** 2)


@njit(cache=True)
def _point(s, p, r, k):
    """Coordinates of position k of route r (-1 and length: the depot)."""
    if k < 0 or k >= s.length[r]:
        u = r // p.n_rounds
        return p.depot_x[u], p.depot_y[u]
    t = s.nodes[r, k]
    return p.target_x[t], p.target_y[t]


@njit(cache=True)
def route_edges(s, p, r):
    """Recompute edge[r, :] and return the route's length."""
    total = 0.0
    px, py = _point(s, p, r, -1)
    for k in range(s.length[r]):
        t = s.nodes[r, k]
        e = _d(px, py, p.target_x[t], p.target_y[t])
        s.edge[r, k] = e
        total += e
        px, py = p.target_x[t], p.target_y[t]
    dx, dy = _point(s, p, r, -1)
    e = _d(px, py, dx, dy)
    s.edge[r, s.length[r]] = e
    return total + e


@njit(cache=True)
def best_position(s, p, r, i):
    """Cheapest insertion position of target i in route r and its added metres."""
    best, best_p = np.inf, -1
    px, py = _point(s, p, r, -1)
    dx, dy = px, py
    xi, yi = p.target_x[i], p.target_y[i]
    d_prev = _d(px, py, xi, yi)  # carried over: each node's distance to i once
    for q in range(s.length[r] + 1):
        if q < s.length[r]:
            t = s.nodes[r, q]
            nx, ny = p.target_x[t], p.target_y[t]
        else:
            nx, ny = dx, dy
        d_next = _d(xi, yi, nx, ny)
        delta = d_prev + d_next - s.edge[r, q]
        if delta < best:
            best, best_p = delta, q
        d_prev = d_next
    return best, best_p


@njit(cache=True)
def insert_at(s, p, r, q, i, delta):
    """Insert target i at position q of route r (``delta``: the added metres)."""
    n = s.length[r]
    ax, ay = _point(s, p, r, q - 1)
    bx, by = _point(s, p, r, q)
    for k in range(n, q, -1):
        s.nodes[r, k] = s.nodes[r, k - 1]
    for k in range(n + 1, q + 1, -1):
        s.edge[r, k] = s.edge[r, k - 1]
    s.nodes[r, q] = i
    s.edge[r, q] = _d(ax, ay, p.target_x[i], p.target_y[i])
    s.edge[r, q + 1] = _d(p.target_x[i], p.target_y[i], bx, by)
    s.length[r] = n + 1
    s.rdist[r] += delta
    s.rhover[r] += p.hover_s[i]
    s.where[i] = r


@njit(cache=True)
def remove_span(s, p, r, first, stop):
    """Remove positions first..stop-1 of route r (the route then shortcuts them)."""
    ax, ay = _point(s, p, r, first - 1)
    bx, by = _point(s, p, r, stop)
    removed = 0.0
    for k in range(first, stop + 1):
        removed += s.edge[r, k]
    for k in range(first, stop):
        t = s.nodes[r, k]
        s.rhover[r] -= p.hover_s[t]
        s.where[t] = -1
    bridge = _d(ax, ay, bx, by)
    s.rdist[r] += bridge - removed
    n = s.length[r]
    width = stop - first
    for k in range(first, n - width):
        s.nodes[r, k] = s.nodes[r, k + width]
    s.edge[r, first] = bridge
    for k in range(first + 1, n - width + 1):
        s.edge[r, k] = s.edge[r, k + width]
    s.length[r] = n - width


@njit(cache=True)
def two_opt(s, p, r):
    """First-improvement 2-opt on route r (depot fixed at both ends); a move
    must gain more than ``p.eps``, so the loop ends."""
    n = s.length[r]
    improved = True
    while improved:
        improved = False
        for i in range(-1, n - 1):
            ax, ay = _point(s, p, r, i)
            bx, by = _point(s, p, r, i + 1)
            d_ab = _d(ax, ay, bx, by)
            for j in range(i + 2, n):
                cx, cy = _point(s, p, r, j)
                ex, ey = _point(s, p, r, j + 1)
                delta = _d(ax, ay, cx, cy) + _d(bx, by, ex, ey) - d_ab - _d(cx, cy, ex, ey)
                if delta < -p.eps:
                    lo, hi = i + 1, j
                    while lo < hi:
                        tmp = s.nodes[r, lo]
                        s.nodes[r, lo] = s.nodes[r, hi]
                        s.nodes[r, hi] = tmp
                        lo += 1
                        hi -= 1
                    s.rdist[r] += delta
                    improved = True
                    bx, by = _point(s, p, r, i + 1)
                    d_ab = _d(ax, ay, bx, by)
    s.rdist[r] = route_edges(s, p, r)


@njit(cache=True)
def or_opt(s, p, r):
    """Move segments of 1-3 targets elsewhere in route r, both orientations."""
    improved = True
    while improved:
        improved = False
        n = s.length[r]
        for seg in range(1, 4):
            if improved:
                break
            for first in range(0, n - seg + 1):
                last = first + seg - 1
                ax, ay = _point(s, p, r, first - 1)
                fx, fy = _point(s, p, r, first)
                lx, ly = _point(s, p, r, last)
                bx, by = _point(s, p, r, last + 1)
                gain = _d(ax, ay, fx, fy) + _d(lx, ly, bx, by) - _d(ax, ay, bx, by)
                if gain <= p.eps:
                    continue
                best, best_k, best_flip = -p.eps, -2, False
                for k in range(-1, n):
                    if k >= first - 1 and k <= last:
                        continue
                    cx, cy = _point(s, p, r, k)
                    ex, ey = _point(s, p, r, k + 1)
                    base = _d(cx, cy, ex, ey)
                    plain = _d(cx, cy, fx, fy) + _d(lx, ly, ex, ey) - base - gain
                    flip = _d(cx, cy, lx, ly) + _d(fx, fy, ex, ey) - base - gain
                    if plain < best:
                        best, best_k, best_flip = plain, k, False
                    if flip < best:
                        best, best_k, best_flip = flip, k, True
                if best_k == -2:
                    continue
                segment = s.nodes[r, first : last + 1].copy()
                if best_flip:
                    segment = segment[::-1].copy()
                # remove, then insert after position best_k (in the old numbering)
                for k in range(first, n - seg):
                    s.nodes[r, k] = s.nodes[r, k + seg]
                at = best_k + 1 if best_k < first else best_k + 1 - seg
                for k in range(n - 1, at + seg - 1, -1):
                    s.nodes[r, k] = s.nodes[r, k - seg]
                for k in range(seg):
                    s.nodes[r, at + k] = segment[k]
                s.rdist[r] += best
                improved = True
                break
    s.rdist[r] = route_edges(s, p, r)


@njit(cache=True)
def objective(s, p):
    """(W(N), total energy) of the state."""
    covered, energy = 0.0, 0.0
    for r in range(s.length.shape[0]):
        u = r // p.n_rounds
        w = p.weights[r % p.n_rounds]
        for k in range(s.length[r]):
            covered += p.values[s.nodes[r, k]] * w
        if s.length[r] > 0:
            energy += p.hover_cost[u] * s.rhover[r] + p.distance_cost[u] * s.rdist[r]
    return covered, energy


@njit(cache=True)
def _copy_route(src, dst, r):
    n = src.length[r]
    dst.length[r] = n
    dst.rdist[r] = src.rdist[r]
    dst.rhover[r] = src.rhover[r]
    for k in range(n):
        dst.nodes[r, k] = src.nodes[r, k]
    for k in range(n + 1):
        dst.edge[r, k] = src.edge[r, k]


@njit(cache=True)
def _save(r, saved, saved_list, n_saved, s, backup):
    """Keep route r's state in ``backup`` (once per iteration) before it changes."""
    if saved[r]:
        return n_saved
    saved[r] = True
    saved_list[n_saved] = r
    _copy_route(s, backup, r)
    return n_saved + 1


@njit(cache=True)
def _restore(saved_list, n_saved, s, backup):
    """Undo an iteration: the saved routes back from ``backup``, ``where`` with them."""
    for j in range(n_saved):
        r = saved_list[j]
        _copy_route(backup, s, r)
        for k in range(s.length[r]):
            s.where[s.nodes[r, k]] = r


@njit(cache=True)
def _empty_like(s):
    return Routes(np.empty_like(s.nodes), s.length.copy(), s.rdist.copy(), s.rhover.copy(),
                  s.where.copy(), np.empty_like(s.edge))


@njit(cache=True)
def search(s, best, p, q, best_w, best_e):
    """Iterations ``q.it_from .. q.it_to - 1`` of ruin and recreate (cooling
    period ``q.period``).

    SISR-style (Christiaens and Vanden Berghe, Transportation Science 54(2),
    2020): remove strings of consecutive targets from routes near a random
    seed, reinsert them and the seed's unvisited neighbours greedily (with
    blinks), 2-opt the routes touched, accept by simulated annealing on
    W(N) - energy_price * energy. ``s`` is modified in place; ``best`` holds
    the best state, best by W(N) and then by least energy. Returns the best
    (W, energy).
    """
    np.random.seed(q.seed + q.it_from)
    n_routes = s.nodes.shape[0]
    n_targets = p.target_x.shape[0]
    neighbours = p.neighbours
    backup = _empty_like(s)
    saved = np.zeros(n_routes, dtype=np.bool_)
    saved_list = np.empty(n_routes, dtype=np.int64)
    touched = np.zeros(n_routes, dtype=np.bool_)
    removed = np.empty(n_targets + neighbours.shape[1], dtype=np.int64)
    cur_w, cur_e = objective(s, p)
    current = cur_w - q.energy_price * cur_e
    for it in range(q.it_from, q.it_to):
        # Geometric cooling over a fixed period, then reheating: the schedule
        # depends on the iteration alone, so a longer run extends a shorter one.
        temperature = q.t_start * (q.t_end / q.t_start) ** (
            (it % q.period) / max(1, q.period - 1))
        n_saved = 0
        touched[:] = False
        # ruin: strings near a random seed target
        seed_t = np.random.randint(n_targets)
        n_removed = 0
        strings = np.random.randint(1, q.max_strings + 1)
        ruined = 0
        for k in range(neighbours.shape[1]):
            if ruined >= strings:
                break
            t = neighbours[seed_t, k]
            r = s.where[t]
            if r < 0 or touched[r]:
                continue
            touched[r] = True
            n_saved = _save(r, saved, saved_list, n_saved, s, backup)
            ruined += 1
            size = np.random.randint(1, min(q.max_string_len, s.length[r]) + 1)
            pos = 0
            for j in range(s.length[r]):
                if s.nodes[r, j] == t:
                    pos = j
                    break
            first = max(0, pos - np.random.randint(0, size))
            stop = min(first + size, s.length[r])
            for j in range(first, stop):
                removed[n_removed] = s.nodes[r, j]
                n_removed += 1
            remove_span(s, p, r, first, stop)
        # recreate: the removed targets and the seed's unvisited neighbours
        extra = 0
        for k in range(neighbours.shape[1]):
            t = neighbours[seed_t, k]
            if s.where[t] < 0:
                removed[n_removed + extra] = t
                extra += 1
        order = removed[: n_removed + extra].copy()
        mode = np.random.randint(3)
        if mode == 0:
            np.random.shuffle(order)
        elif mode == 1:  # most valuable first
            keys = -p.values[order] + 1e-9 * np.random.random(order.shape[0])
            order = order[np.argsort(keys)]
        # mode 2: the seed's neighbour order (closest first) as collected
        n_saved = recreate(order, s, p, 0.01, touched, saved, saved_list, n_saved, backup,
                           q.granular)
        cand_w, cand_e = objective(s, p)
        if q.polish or cand_w > best_w + 1e-9:
            # A contender for the best: polish the flights it changed (2-opt only
            # shortens them, so it stays acceptable).
            for j in range(n_saved):
                r = saved_list[j]
                if s.length[r] > 2:
                    two_opt(s, p, r)
                    if q.polish:
                        or_opt(s, p, r)
            cand_w, cand_e = objective(s, p)
        candidate = cand_w - q.energy_price * cand_e
        accept = candidate >= current
        if not accept:
            accept = np.random.random() < math.exp((candidate - current)
                                                   / max(temperature, 1e-12))
        if accept:
            current = candidate
            if cand_w > best_w + 1e-9 or (cand_w > best_w - 1e-9 and cand_e < best_e - 1e-9):
                best_w, best_e = cand_w, cand_e
                for r in range(n_routes):
                    _copy_route(s, best, r)
                best.where[:] = s.where
        else:
            for t in order:
                s.where[t] = -1
            _restore(saved_list, n_saved, s, backup)
        for j in range(n_saved):
            saved[saved_list[j]] = False
    return best_w, best_e


@njit(cache=True)
def recreate(order, s, p, blink, touched, saved, saved_list, n_saved, backup, granular):
    """Insert each target of ``order`` where it earns the most: the earliest
    round (highest weight) with a feasible position, then the least added
    energy. With ``granular`` > 0 only the flights holding one of the
    target's ``granular`` nearest neighbours, and each drone's first empty
    round, are tried (a granular neighbourhood); otherwise every flight."""
    n_routes = s.length.shape[0]
    n_rounds = p.n_rounds
    n_drones = n_routes // n_rounds
    neighbours = p.neighbours
    candidate = np.zeros(n_routes, dtype=np.bool_)
    for idx in range(order.shape[0]):
        i = order[idx]
        if s.where[i] >= 0:
            continue
        if granular > 0:
            candidate[:] = False
            for k in range(min(granular, neighbours.shape[1])):
                r = s.where[neighbours[i, k]]
                if r >= 0:
                    candidate[r] = True
            for u in range(n_drones):
                for n in range(n_rounds):
                    r = u * n_rounds + n
                    if s.length[r] == 0:
                        candidate[r] = True
                        break
        best_w, best_e, best_r, best_p, best_delta = 0.0, np.inf, -1, -1, 0.0
        hover = p.hover_s[i]
        for r in range(n_routes):
            if granular > 0 and not candidate[r]:
                continue
            w = p.weights[r % n_rounds]
            if w <= 0.0 or w < best_w:
                continue
            if blink > 0.0 and np.random.random() < blink:
                continue
            u = r // n_rounds
            a, b = p.hover_cost[u], p.distance_cost[u]
            slack = p.battery[u] - a * (s.rhover[r] + hover) - b * s.rdist[r]
            if slack < 0.0 or (w == best_w and a * hover >= best_e):
                continue  # no room for the hover alone, or cannot beat the best found
            delta, position = best_position(s, p, r, i)
            if b * delta > slack:
                continue
            added = a * hover + b * delta
            if w > best_w or added < best_e:
                best_w, best_e, best_r, best_p, best_delta = w, added, r, position, delta
        if best_r >= 0:
            n_saved = _save(best_r, saved, saved_list, n_saved, s, backup)
            insert_at(s, p, best_r, best_p, i, best_delta)
            touched[best_r] = True
    return n_saved


@njit(cache=True)
def build_start(s, p, near):
    """Polish the flights already in the state (2-opt, Or-opt), insert every
    target not yet flown (most valuable first, then nearest to a depot), and
    return the state's (W(N), energy). One compiled entry point, so that a
    run loads few functions from numba's cache."""
    n_routes = s.length.shape[0]
    for r in range(n_routes):
        s.rdist[r] = route_edges(s, p, r)
        total = 0.0
        for k in range(s.length[r]):
            total += p.hover_s[s.nodes[r, k]]
        s.rhover[r] = total
        if s.length[r] > 2:
            two_opt(s, p, r)
            or_opt(s, p, r)
    left = np.flatnonzero(s.where < 0)
    by_near = left[np.argsort(near[left], kind="mergesort")]
    order = by_near[np.argsort(-p.values[by_near], kind="mergesort")]
    saved = np.zeros(n_routes, dtype=np.bool_)
    recreate(order, s, p, 0.0, np.zeros(n_routes, dtype=np.bool_), saved,
             np.empty(n_routes, np.int64), 0, _empty_like(s), 0)
    return objective(s, p)
