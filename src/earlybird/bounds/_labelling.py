"""Pricing for the route bound: the best ng-route by labelling (numba).

An ng-route (Baldacci, Mingozzi and Roberti, Operations Research 59(5),
2011) may revisit a target only after leaving its ng-neighbourhood: every
elementary flight is an ng-route, so the best ng-route's prize is an upper
bound on the best flight's. Each target i has a neighbourhood N(i) of at
most ``NG`` targets (itself and its nearest ones); a label at target j
remembers which of N(j) it has visited since they entered the neighbourhood
(bits over N(j)'s positions), and may not extend to a remembered target.

Labels: (target, energy used, prize collected, memory). Extending to j adds
the leg's and j's hover energy and j's prize, and must leave the energy to
fly home within the battery. A label dominates another at the same target
when it used no more energy, collected no less prize and remembers a subset
(every extension of the second is open to the first, and is no worse).
Labels are extended in order of creation; a label cap stops the search
early (``complete`` False: the caller then uses a weaker valid bound).

Bidirectional (Righini and Salani, Discrete Optimization 3(3), 2006): with
legs of the same length both ways, a label read backwards is a flight's
end, so one labelling serves both directions. Labels are extended only
while their energy is at most ``half`` (>= half the battery B); the answer
is the best join of a forward label L (at i) with a backward label M (at j,
energy <= half) over the leg i -> j, within B, whose memories do not clash
(j not remembered by L, i not by M, no target remembered by both). Every
elementary flight is covered: cut it at the first target where its energy
passes ``half``; the part up to there is a label (its parent was extended),
the rest read backwards uses less than B - half <= half (a label); labels
that dominate those two fit the battery together, collect no less, and
remember subsets of the two parts, which are disjoint. The labelling needs
far fewer labels: a flight of 40 targets is two of 20.

Open flights (``open_end``: the flight ends at a landing point l, not at
its depot d; the legs between targets the same both ways, those at the two
ends not): a label read backwards is no longer a flight's end, as its last
leg would be into d. So the labelling keeps two kinds of labels, compared
for dominance only with their own kind: forward ones from d (first leg
d -> j, energy checked with the leg j -> l) and backward ones from l
(first leg j -> l read backwards, checked with the leg d -> j), both
extended while within ``half``; every label of either kind is a flight
(its prize counts for the best). The join takes a forward label L at i and
a backward label M at j, as above. Validity as above: cut an elementary
flight d -> v_1 .. v_k -> l at the first v_p where its energy from d
passes ``half``; the part d .. v_p is a forward label, and v_{p+1} .. v_k
-> l read backwards is a backward label (energy below B - half <= half),
so a join of labels that dominate them, of the same kinds, is at least the
flight. The completion bound of a backward label bounds every flight that
ends with it, as a forward label's bounds every flight that starts with it
(the target shares, ``all_tours``, count the two ends).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit, objmode

from earlybird.engines.numba_cache import seed_user_cache
from earlybird.stopping import interrupted

NG = 8
"""Size of each target's ng-neighbourhood (itself included)."""

JOIN_WORK = 200
"""Pairs tried per label by the join of a labelling cut short: there the
join's best hardly matters (the frontier bounds), and trying every pair of
300,000 labels took 50 s where the labelling took 5."""

PER_NODE = 1024
"""Labels kept per target for dominance checks (later ones are extended
but not compared: fewer are pruned, none is lost)."""


@njit(cache=True)
def best_ng_route(dist, depot, prize, hover_energy, per_metre, battery, ng_nodes, ng_pos,
                  max_labels, threshold=np.inf, k_max=0, share_cost=None, incumbent=0.0,
                  half=np.inf, relaxed=False, deadline=np.inf, join_work=-1,
                  open_end=False):
    """(best prize, its route, complete, best elementary prize, its route,
    more routes, frontier, labels made) over ng-routes from ``depot`` and back within
    ``battery``; targets with prize
    <= 0 are skipped. Elementary routes are tracked for up to 128 targets
    (a route as a column must visit each target once); beyond, the
    elementary result is the best route's, deduplicated by the caller.
    With ``k_max`` > 0, also up to ``k_max`` more elementary routes of prize
    above ``threshold`` (the best first, at most one ending at each target),
    as rows of a -1 padded array.

    ``dist``: leg lengths over targets 0..n-1 and the depot node; ``ng_nodes[j]``:
    N(j) (-1 padded); ``ng_pos[i, k]``: k's position in N(i), or -1.

    ``share_cost[j]`` (optional): a lower bound on the energy any flight spends
    on target j beyond the energy of the label that reaches it (its hover and
    half its two shortest legs). A label whose prize plus the fractional
    knapsack of prizes within its energy left cannot beat the best route so
    far, nor ``threshold``, is not extended. That bound holds for elementary
    completions (an ng-route may collect a prize twice), and dominance maps
    an elementary flight onto a dominating label's extension with the same
    (elementary) completion, so no elementary flight that beats
    ``threshold`` is lost: the best prize returned is at least the best
    elementary flight's when that beats ``threshold``, and otherwise no
    elementary flight beats ``threshold``; that is all the bound needs.
    ``incumbent``: the prize of a flight known to the caller; the best prize
    returned is then at least that, with an empty route when none beats it.

    ``frontier``: when the label cap cut the search short (``complete``
    False), a bound on the prize of every route it did not see (the best
    completion bound of the labels left; infinite without ``share_cost``):
    then no elementary flight beats max(best, threshold, frontier).

    ``half`` < ``battery``: bidirectional (module docstring); the best prize
    and route are then the best join's, and the extra columns include the
    best elementary join at each target. ``relaxed``: labels are elementary
    and compared without their memories, which makes the labelling a
    heuristic (its routes are flights, its prizes not bounds).

    ``open_end``: the flight ends elsewhere (a landing point): ``dist[j,
    depot]`` is then the leg from j to the landing point and ``dist[depot,
    j]`` the leg from the depot; bidirectional, the backward labels start
    at the landing point (module docstring, "Open flights"). The legs
    between targets must still be the same both ways.

    ``deadline`` (a ``time.perf_counter()`` time): past it, or at the user's
    Ctrl-C (``earlybird.stopping``), the labelling stops as if cut short by
    the label cap. The join then tries at most
    ``join_work`` pairs per label (-1: ``JOIN_WORK`` when the labelling was
    cut short, no limit when it is complete) and stops at the deadline too;
    a join stopped early makes the result cut short, its frontier covering
    every flight through the labels above ``half`` (docs/optimisation.md).
    """
    n = prize.shape[0]
    half = max(half, battery / 2)  # a split below half the battery loses flights
    bounded = share_cost is not None
    if bounded:  # targets by prize per energy, the free ones first
        ratio = np.empty(n)
        for j in range(n):
            c = share_cost[j]
            ratio[j] = np.inf if c <= 0 else prize[j] / c
        by_ratio = np.argsort(-ratio)
    else:
        by_ratio = np.arange(0, dtype=np.int64)
    cap = max_labels
    lab_node = np.empty(cap, np.int64)
    lab_energy = np.empty(cap)
    lab_prize = np.empty(cap)
    lab_mem = np.empty(cap, np.int64)
    lab_parent = np.empty(cap, np.int64)
    lab_alive = np.zeros(cap, np.bool_)
    lab_v0 = np.zeros(cap, np.int64)  # targets visited (bits 0-63, 64-127)
    lab_v1 = np.zeros(cap, np.int64)
    lab_elem = np.zeros(cap, np.bool_)
    lab_dir = np.zeros(cap, np.int64)  # 1: a backward label (open, bidirectional)
    track = n <= 128
    best_elem, best_elem_label = 0.0, -1
    two_ends = open_end and half < battery and track
    n_dir = 2 if two_ends else 1
    # per target and direction (at dr * n + j): the labels there, for dominance
    per_node = np.full((n_dir * n, PER_NODE), -1, np.int64)
    per_count = np.zeros(n_dir * n, np.int64)
    count = 0
    best, best_label = incumbent, -1  # a known flight's prize (its route empty)
    complete = True
    for at in range(n_dir * n):  # first legs from the depot (and into the landing point)
        dr, j = at // n, at % n
        if prize[j] <= 0:
            continue
        first, last = (dist[depot, j], dist[j, depot]) if dr == 0 else (dist[j, depot],
                                                                       dist[depot, j])
        e = per_metre * first + hover_energy[j]
        if e + per_metre * last > battery + 1e-9:
            continue
        if count >= cap:
            complete = False
            break
        lab_node[count], lab_energy[count], lab_prize[count] = j, e, prize[j]
        lab_mem[count] = 1 << ng_pos[j, j]
        lab_parent[count] = -1
        lab_alive[count] = True
        lab_elem[count] = True
        lab_dir[count] = dr
        if track:
            if j < 64:
                lab_v0[count] = np.int64(1) << j
            else:
                lab_v1[count] = np.int64(1) << (j - 64)
        if prize[j] > best_elem:
            best_elem, best_elem_label = prize[j], count
        if per_count[at] < PER_NODE:
            per_node[at, per_count[at]] = count
            per_count[at] += 1
        if prize[j] > best:
            best, best_label = prize[j], count
        count += 1
    started = complete  # every first leg has its label
    head = 0
    while head < count and complete:
        if head % 1024 == 0 and _stop(deadline):
            complete = False
            break
        if not lab_alive[head]:
            head += 1
            continue
        i = lab_node[head]
        dr = lab_dir[head]
        if lab_energy[head] > half:  # bidirectional: a forward label only
            head += 1
            continue
        if bounded:  # the completion bound (docstring)
            ub = lab_prize[head] + _completion(prize, share_cost, by_ratio,
                                               battery - lab_energy[head])
            if ub <= max(best, threshold):
                head += 1
                continue
        for j in range(n):
            if prize[j] <= 0 or j == i:
                continue
            p = ng_pos[i, j]
            if p >= 0 and (lab_mem[head] >> p) & 1:
                continue  # remembered: no revisit yet
            if relaxed and track and ((lab_v1[head] >> (j - 64)) & 1 if j >= 64
                                      else (lab_v0[head] >> j) & 1):
                continue  # the heuristic: elementary flights only
            # (a backward label flies j -> i, then on to the landing point)
            leg, last = (dist[i, j], dist[j, depot]) if dr == 0 else (dist[j, i],
                                                                     dist[depot, j])
            e = lab_energy[head] + per_metre * leg + hover_energy[j]
            if e + per_metre * last > battery + 1e-9:
                continue
            value = lab_prize[head] + prize[j]
            at = dr * n + j
            # memory at j: the members of N(j) remembered at i, and j itself
            mem = 1 << ng_pos[j, j]
            for q in range(ng_nodes.shape[1]):
                k = ng_nodes[j, q]
                if k < 0:
                    break
                pk = ng_pos[i, k]
                if pk >= 0 and (lab_mem[head] >> pk) & 1:
                    mem |= 1 << q
            # dominance against the labels at j
            dominated = False
            for t in range(per_count[at]):
                other = per_node[at, t]
                if other < 0 or not lab_alive[other]:
                    continue
                if (lab_energy[other] <= e + 1e-12 and lab_prize[other] >= value - 1e-12
                        and (relaxed or (lab_mem[other] & mem) == lab_mem[other])):
                    dominated = True
                    break
            if dominated:
                continue
            if count >= cap:  # before the new label retires any: none is lost
                complete = False
                break
            for t in range(per_count[at]):  # the new label may dominate old ones
                other = per_node[at, t]
                if other < 0 or not lab_alive[other]:
                    continue
                if (e <= lab_energy[other] + 1e-12 and value >= lab_prize[other] - 1e-12
                        and (relaxed or (mem & lab_mem[other]) == mem)):
                    lab_alive[other] = False
                    per_node[at, t] = -1
            lab_node[count], lab_energy[count], lab_prize[count] = j, e, value
            lab_mem[count], lab_parent[count], lab_alive[count] = mem, head, True
            lab_dir[count] = dr
            if track:
                if j < 64:
                    seen = (lab_v0[head] >> j) & 1
                    lab_v0[count] = lab_v0[head] | (np.int64(1) << j)
                    lab_v1[count] = lab_v1[head]
                else:
                    seen = (lab_v1[head] >> (j - 64)) & 1
                    lab_v0[count] = lab_v0[head]
                    lab_v1[count] = lab_v1[head] | (np.int64(1) << (j - 64))
                lab_elem[count] = lab_elem[head] and seen == 0
                if lab_elem[count] and value > best_elem:
                    best_elem, best_elem_label = value, count
            slot = -1
            for t in range(per_count[at]):
                if per_node[at, t] < 0:
                    slot = t
                    break
            if slot < 0 and per_count[at] < PER_NODE:
                slot = per_count[at]
                per_count[at] += 1
            if slot >= 0:
                per_node[at, slot] = count
            if value > best:
                best, best_label = value, count
            count += 1
        head += 1
    # Cut short: every route not seen extends a label from head on (the
    # others were extended, pruned below the cut, or dominated by one that
    # was), so the best of their completion bounds bounds it.
    frontier = -np.inf
    if not complete:
        frontier = np.inf
        if bounded and started:
            frontier = -np.inf
            for q in range(head, count):
                if lab_alive[q] and lab_energy[q] <= half:
                    ub = lab_prize[q] + _completion(prize, share_cost, by_ratio,
                                                    battery - lab_energy[q])
                    frontier = max(frontier, ub)
    # Bidirectional (docstring): join a forward label at i, over the leg
    # i -> j, with a backward label at j (a label of energy <= half, read
    # in reverse: the legs are symmetric).
    pair_a, pair_c = -1, -1
    elem_a, elem_c = -1, -1
    end_a = np.full(n, -1, np.int64)
    end_c = np.full(n, -1, np.int64)
    end_val = np.full(n, -np.inf)
    joined = half < battery and track
    join_cut = False
    if joined:
        floor = max(best, threshold)
        # the memories as target sets
        m0 = np.zeros(count, np.int64)
        m1 = np.zeros(count, np.int64)
        for q in range(count):
            i = lab_node[q]
            for p in range(ng_nodes.shape[1]):
                if (lab_mem[q] >> p) & 1:
                    k = ng_nodes[i, p]
                    if k < 64:
                        m0[q] |= np.int64(1) << k
                    else:
                        m1[q] |= np.int64(1) << (k - 64)
        # backward labels per target, by prize (most first)
        order = np.argsort(-lab_prize[:count])
        start = np.zeros(n + 1, np.int64)
        backward = 1 if two_ends else 0  # (closed: every label serves both ways)
        for q in order:
            if lab_alive[q] and lab_energy[q] <= half and lab_dir[q] == backward:
                start[lab_node[q] + 1] += 1
        for j in range(n):
            start[j + 1] += start[j]
        back = np.empty(start[n], np.int64)
        fill = start[:n].copy()
        for q in order:
            if lab_alive[q] and lab_energy[q] <= half and lab_dir[q] == backward:
                j = lab_node[q]
                back[fill[j]] = q
                fill[j] += 1
        # the same per target by energy (least first), with the most prize
        # among the labels up to each: a bound on what a join can add
        by_energy = back.copy()
        most = np.empty(start[n])
        for j in range(n):
            seg = back[start[j]:start[j + 1]]
            if seg.shape[0] == 0:
                continue
            seg = seg[np.argsort(lab_energy[seg], kind="mergesort")]
            by_energy[start[j]:start[j + 1]] = seg
            top = -np.inf
            for t in range(seg.shape[0]):
                top = max(top, lab_prize[seg[t]])
                most[start[j] + t] = top
        best_join = max(best, threshold)
        diverse = threshold if k_max > 0 else np.inf  # columns per i wanted above it
        state = np.array([best_join, best_elem])
        pairs = np.array([-1, -1, -1, -1])  # best (a, c), best elementary (a, c)
        # a labelling cut short gets a join of bounded work (JOIN_WORK pairs
        # per label): its columns help, its prize hardly (the frontier bounds)
        work = 0
        per_label = join_work if join_work >= 0 else (JOIN_WORK if not complete else -1)
        budget = per_label * count if per_label >= 0 else np.iinfo(np.int64).max
        for a in range(count):
            if work > budget or (a % 1024 == 0 and _stop(deadline)):
                join_cut = True
                break
            if not lab_alive[a] or lab_dir[a] != 0:
                continue
            i = lab_node[a]
            left_a = battery - lab_energy[a]
            if bounded and lab_prize[a] + _completion(prize, share_cost, by_ratio,
                                                      left_a) <= min(state[0], floor):
                continue
            for j in range(n):
                if j == i or start[j] == start[j + 1]:
                    continue
                if lab_prize[a] + lab_prize[back[start[j]]] <= min(state[0],
                                                                   max(end_val[i], diverse)):
                    continue  # not even the most prize at j would do
                p = ng_pos[i, j]
                if p >= 0 and (lab_mem[a] >> p) & 1:
                    continue
                left = left_a - per_metre * dist[i, j] + 1e-9
                # the labels at j within the energy left: a prefix by energy
                lo, hi = start[j], start[j + 1]
                while lo < hi:
                    mid = (lo + hi) // 2
                    if lab_energy[by_energy[mid]] <= left:
                        lo = mid + 1
                    else:
                        hi = mid
                if lo == start[j]:
                    continue
                # worth a look: more than the best join, or an elementary
                # column ending at i that prices out
                if lab_prize[a] + most[lo - 1] <= min(state[0], max(end_val[i], diverse)):
                    continue
                for t in range(start[j], start[j + 1]):  # by prize, to the first that fits
                    work += 1
                    c = back[t]
                    total = lab_prize[a] + lab_prize[c]
                    if total <= min(state[0], max(end_val[i], diverse)):
                        break
                    if lab_energy[c] > left:
                        continue
                    if (m0[a] & m0[c]) != 0 or (m1[a] & m1[c]) != 0:
                        continue
                    pc = ng_pos[j, i]
                    if pc >= 0 and (lab_mem[c] >> pc) & 1:
                        continue
                    if total > state[0]:
                        state[0], pairs[0], pairs[1] = total, a, c
                    if (lab_elem[a] and lab_elem[c] and (lab_v0[a] & lab_v0[c]) == 0
                            and (lab_v1[a] & lab_v1[c]) == 0):
                        if total > state[1]:
                            state[1], pairs[2], pairs[3] = total, a, c
                        if total > end_val[i]:
                            end_val[i], end_a[i], end_c[i] = total, a, c
                            if k_max > 0 and k_max < n:  # only the k_max best are kept:
                                # wanted above the k_max-th best so far
                                diverse = max(diverse, np.partition(end_val, n - k_max)[n - k_max])
                        break
        best_join, best_elem = state[0], state[1]
        if join_cut:
            complete = False
            if not bounded:
                frontier = np.inf
            elif started:  # (else the frontier is infinite already)
                # a flight whose labels up to ``half`` were all extended reaches
                # a label above ``half`` (or one that dominates it): its prize is
                # at most that label's completion bound (docs/optimisation.md)
                for q in range(count):
                    if lab_alive[q] and lab_energy[q] > half:
                        ub = lab_prize[q] + _completion(prize, share_cost, by_ratio,
                                                        battery - lab_energy[q])
                        frontier = max(frontier, ub)
        pair_a, pair_c, elem_a, elem_c = pairs[0], pairs[1], pairs[2], pairs[3]
        if pair_a >= 0:
            best = best_join
    # the routes of the best labels (targets may repeat in an ng-route)
    if not track:
        best_elem_label, best_elem = best_label, best
    if pair_a >= 0:
        route = _joined(pair_a, pair_c, lab_node, lab_parent)
    else:
        route = _flown(best_label, lab_node, lab_parent, lab_dir)
    if elem_a >= 0:
        elementary = _joined(elem_a, elem_c, lab_node, lab_parent)
    else:
        elementary = _flown(best_elem_label, lab_node, lab_parent, lab_dir)
    more = np.full((0, 1), -1, np.int64)
    if k_max > 0 and track:
        # the best elementary label ending at each target (diverse columns,
        # not the prefixes of one route)
        for q in range(count):
            if lab_elem[q] and lab_prize[q] > threshold:
                j = lab_node[q]
                if lab_prize[q] > end_val[j]:
                    end_val[j], end_a[j], end_c[j] = lab_prize[q], q, -1
        picks = np.flatnonzero((end_a >= 0) & (end_val > threshold))
        order = np.argsort(-end_val[picks])[:k_max]
        width = 1
        for q in order:
            width = max(width, len(_joined_flown(end_a[picks[q]], end_c[picks[q]], lab_node,
                                                 lab_parent, lab_dir)))
        more = np.full((len(order), width), -1, np.int64)
        for r in range(len(order)):
            path = _joined_flown(end_a[picks[order[r]]], end_c[picks[order[r]]], lab_node,
                                 lab_parent, lab_dir)
            more[r, : len(path)] = path
    return best, route, complete, best_elem, elementary, more, frontier, count


@njit(cache=True)
def _stop(deadline):
    """Past ``deadline`` (a ``time.perf_counter()`` time), or the user's
    Ctrl-C (:func:`earlybird.stopping.interrupted`): read through object
    mode, every 1024 labels."""
    with objmode(stop="boolean"):
        stop = _should_stop(deadline)
    return stop


def _should_stop(deadline: float) -> bool:
    return time.perf_counter() > deadline or interrupted()


@njit(cache=True)
def _completion(prize, share_cost, by_ratio, left):
    """The fractional knapsack of positive prizes, each target costing its
    ``share_cost``, within energy ``left`` (targets by prize per energy)."""
    total = 0.0
    for q in range(by_ratio.shape[0]):
        j = by_ratio[q]
        if prize[j] <= 0:
            continue
        c = share_cost[j]
        if c <= left:
            total += prize[j]
            left -= max(c, 0.0)
        else:
            total += prize[j] * left / c
            break
    return total


@njit(cache=True)
def _joined(a, c, lab_node, lab_parent):
    """A forward label's route, then a backward label's reversed (c < 0: none)."""
    first = _route(a, lab_node, lab_parent)
    if c < 0:
        return first
    second = _route(c, lab_node, lab_parent)[::-1]
    return np.concatenate((first, second))


@njit(cache=True)
def _flown(label, lab_node, lab_parent, lab_dir):
    """A label's route in the order flown (a backward label's reversed)."""
    route = _route(label, lab_node, lab_parent)
    if label >= 0 and lab_dir[label] == 1:
        return route[::-1].copy()
    return route


@njit(cache=True)
def _joined_flown(a, c, lab_node, lab_parent, lab_dir):
    """:func:`_joined`, or a lone label's route in the order flown (c < 0)."""
    if c < 0:
        return _flown(a, lab_node, lab_parent, lab_dir)
    return _joined(a, c, lab_node, lab_parent)


@njit(cache=True)
def _route(label, lab_node, lab_parent):
    length = 0
    at = label
    while at >= 0:
        length += 1
        at = lab_parent[at]
    route = np.empty(length, np.int64)
    at = label
    for q in range(length - 1, -1, -1):
        route[q] = lab_node[at]
        at = lab_parent[at]
    return route


def ng_neighbourhoods(dist: np.ndarray, size: int = NG) -> tuple[np.ndarray, np.ndarray]:
    """N(i) = i and its size-1 nearest targets (by leg length); positions.
    ``size`` from 3 (the completion bound needs each target's two nearest
    in its neighbourhood) to 63 (the memory is a 64-bit word)."""
    if not 3 <= size <= 63:
        raise ValueError(f"ng-neighbourhood size must be in 3..63, got {size}")
    n = dist.shape[0]
    width = size
    size = min(size, n)
    order = np.argsort(dist + np.diag(np.full(n, -1.0)), axis=1, kind="stable")[:, :size]
    nodes = np.full((n, width), -1, dtype=np.int64)
    nodes[:, :size] = order
    pos = np.full((n, n), -1, dtype=np.int64)
    rows = np.repeat(np.arange(n), size)
    pos[rows, order.ravel()] = np.tile(np.arange(size), n)
    return nodes, pos


# Last, once every type its index names exists: a read-only installation
# gets these kernels from the wheel too (earlybird/engines/numba_cache.py).
seed_user_cache(__file__)
