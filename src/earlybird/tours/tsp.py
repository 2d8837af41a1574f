"""Visiting orders (cyclic TSP tours) over points in the plane.

Two methods:

``"2opt"`` (default)
    Greedy-edge construction on k-nearest-neighbour candidate edges, then
    2-opt and Or-opt (segments of 1-3 points, both orientations) with
    neighbour lists and a work queue ("don't-look bits"), to a local optimum.
    Bentley, "Fast algorithms for geometric traveling salesman problems",
    ORSA J. Computing 4(4), 1992, DOI 10.1287/ijoc.4.4.387. No guarantee;
    typically 4-6 % above optimal on uniform points. About
    O(n log n + moves * n) time, O(k n) memory. Deterministic.
``"christofides"``
    Christofides' 3/2-approximation as networkx implements it
    (``networkx.algorithms.approximation.christofides``), faithful to the
    paper (Sec. V-B). O(n^3) time and O(n^2) memory: about 13 s on 651 points.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from earlybird.stopping import Budget
from earlybird.tours.neighbours import nearest_neighbours

TSP_METHODS = ("2opt", "christofides")

_EPS = 1e-9
GREEDY_LIMIT = 50_000
"""Largest point set whose start tour is built by greedy edge."""


def cyclic_tour(xy: NDArray[np.float64], method: str = "2opt",
                budget: Budget | None = None,
                matrix: NDArray[np.float64] | None = None) -> NDArray[np.intp]:
    """A cyclic visiting order of the points ``xy`` (shape (n, 2)).

    Returns a permutation of ``range(n)``; the tour closes from its last
    point back to its first. With ``budget``, 2-opt and Or-opt stop when it
    is exhausted (the tour so far is a valid one, only longer). ``matrix``
    (n, n): symmetric leg lengths to use instead of straight lines (restricted
    airspace, :mod:`earlybird.model.distances`); neighbour lists then come from it.
    """
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    if method not in TSP_METHODS:
        raise ValueError(f"unknown TSP method {method!r} (known: {', '.join(TSP_METHODS)})")
    if matrix is not None and np.shape(matrix) != (n, n):
        raise ValueError(f"matrix: must be {n} x {n}, got {np.shape(matrix)}")
    if n <= 3:
        return np.arange(n, dtype=np.intp)
    if method == "christofides":
        return _christofides(xy, matrix)
    neighbours = _neighbour_lists(xy, k=10, matrix=matrix)
    # Greedy edge (pure Python) gives the better start; beyond GREEDY_LIMIT
    # points a spanning-tree preorder (compiled, scipy) is ten times faster.
    tour = (_greedy_edge_tour(xy, neighbours, matrix) if n <= GREEDY_LIMIT
            else _tree_preorder_tour(xy, neighbours))
    return np.asarray(_two_opt_or_opt(xy, tour, neighbours, budget, matrix), dtype=np.intp)


def tour_length(xy: NDArray[np.float64], order: NDArray[np.intp]) -> float:
    """Length of the closed tour through ``xy`` in ``order``."""
    pts = xy[np.append(order, order[:1])]
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def _christofides(xy: NDArray[np.float64],
                  matrix: NDArray[np.float64] | None = None) -> NDArray[np.intp]:
    # Christofides, step by step as networkx's christofides() does it, but
    # with the spanning tree from scipy and the matching graph built only on
    # the odd-degree vertices (networkx copies the complete graph first).
    import networkx as nx
    from scipy.sparse.csgraph import minimum_spanning_tree

    if matrix is None:
        diff = xy[:, None, :] - xy[None, :, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
    else:
        dist = np.asarray(matrix, dtype=float)
    # scipy reads 0 as "no edge": keep coincident points connected.
    tree = minimum_spanning_tree(np.where(dist > 0, dist, 1e-12)).tocoo()
    degree = np.bincount(np.concatenate([tree.row, tree.col]), minlength=len(xy))
    odd = np.flatnonzero(degree % 2)
    complete = nx.Graph()
    iu, ju = np.triu_indices(len(odd), k=1)
    complete.add_weighted_edges_from(
        zip(odd[iu].tolist(), odd[ju].tolist(), dist[odd[iu], odd[ju]].tolist(),
            strict=True)
    )
    matching = nx.min_weight_matching(complete)
    multigraph = nx.MultiGraph()
    multigraph.add_nodes_from(range(len(xy)))
    multigraph.add_edges_from(zip(tree.row.tolist(), tree.col.tolist(), strict=True))
    multigraph.add_edges_from(matching)
    seen: set[int] = set()
    order = []
    for u, _ in nx.eulerian_circuit(multigraph, source=0):
        if u not in seen:  # shortcut repeated vertices
            seen.add(u)
            order.append(u)
    return np.asarray(order, dtype=np.intp)


def _neighbour_lists(xy: NDArray[np.float64], k: int,
                     matrix: NDArray[np.float64] | None = None) -> list[list[int]]:
    if matrix is None:
        _, idx = nearest_neighbours(xy, k + 1)
    else:
        m = min(k + 1, len(xy))
        idx = np.argpartition(matrix, m - 1, axis=1)[:, :m]
        rows = np.arange(len(xy))[:, None]
        idx = idx[rows, np.argsort(matrix[rows, idx], axis=1, kind="stable")]
    return [row[row != i].tolist() for i, row in enumerate(idx)]


def _tree_preorder_tour(xy: NDArray[np.float64], neighbours: list[list[int]]) -> list[int]:
    """The double-tree tour: a depth-first preorder of a minimum spanning tree of
    the k-nearest-neighbour graph (at most twice the optimal length on a metric
    when the graph holds the whole tree; Rosenkrantz, Stearns and Lewis, SIAM J.
    Computing 6(3), 1977). When that graph falls apart, its pieces follow one
    another; 2-opt and Or-opt then repair the joins."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import (
        connected_components,
        depth_first_order,
        minimum_spanning_tree,
    )

    n = len(xy)
    a = np.repeat(np.arange(n), [len(row) for row in neighbours])
    b = np.concatenate([np.asarray(row, dtype=np.intp) for row in neighbours])
    length = np.maximum(np.hypot(*(xy[a] - xy[b]).T), 1e-12)  # 0 would mean "no edge"
    tree = minimum_spanning_tree(coo_matrix((length, (a, b)), shape=(n, n)).tocsr())
    tree = (tree + tree.T).tocsr()
    count, label = connected_components(tree, directed=False)
    roots = np.unique(label, return_index=True)[1]  # the first point of each piece
    tour: list[int] = []
    for root in roots.tolist():
        order = depth_first_order(tree, root, directed=False, return_predecessors=False)
        tour.extend(order.tolist())
    return tour


def _greedy_edge_tour(xy: NDArray[np.float64], neighbours: list[list[int]],
                      matrix: NDArray[np.float64] | None = None) -> list[int]:
    """Greedy matching: shortest candidate edges first, no degree 3, no subcycle."""
    n = len(xy)
    a = np.repeat(np.arange(n), [len(row) for row in neighbours])
    b = np.concatenate([np.asarray(row, dtype=np.intp) for row in neighbours])
    keep = a < b
    a, b = a[keep], b[keep]
    length = np.hypot(*(xy[a] - xy[b]).T) if matrix is None else matrix[a, b]
    order = np.lexsort((b, a, length))
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    degree = [0] * n
    adjacent: list[list[int]] = [[] for _ in range(n)]
    for i, j in zip(a[order].tolist(), b[order].tolist(), strict=True):
        if degree[i] < 2 and degree[j] < 2:
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[ri] = rj
                degree[i] += 1
                degree[j] += 1
                adjacent[i].append(j)
                adjacent[j].append(i)
    # Paths (fragments) from the greedy matching, then chain them by always
    # jumping to the nearest free fragment end.
    seen = [False] * n
    fragments = []
    for start in range(n):
        if seen[start] or degree[start] == 2:
            continue
        path = [start]
        seen[start] = True
        prev, cur = -1, start
        while True:
            nxt = [v for v in adjacent[cur] if v != prev]
            if not nxt or seen[nxt[0]]:
                break
            prev, cur = cur, nxt[0]
            seen[cur] = True
            path.append(cur)
        fragments.append(path)
    if not fragments:  # the greedy edges closed one Hamiltonian path? cannot: no cycle
        fragments = [[0]]
    ends = np.array([[f[0], f[-1]] for f in fragments], dtype=np.intp)
    used = np.zeros(len(fragments), dtype=bool)
    tour = list(fragments[0])
    used[0] = True
    for _ in range(len(fragments) - 1):
        if matrix is None:
            d = np.hypot(*(xy[ends] - xy[tour[-1]]).transpose(2, 0, 1))  # (f, 2)
        else:
            d = matrix[tour[-1]][ends].astype(float)
        d[used] = np.inf
        f, side = divmod(int(np.argmin(d)), 2)
        used[f] = True
        tour.extend(fragments[f] if side == 0 else fragments[f][::-1])
    return tour


def improvement_threshold(xy: NDArray[np.float64]) -> float:
    """Smallest gain that counts as an improvement: relative to the extent of
    the points, so that round-off in sums of long legs never looks like a gain
    (an absolute 1e-9 let far-away points cycle forever)."""
    extent = float(np.ptp(xy, axis=0).max()) if len(xy) else 0.0
    return _EPS * max(1.0, extent)


def _two_opt_or_opt(
    xy: NDArray[np.float64], tour: list[int], neighbours: list[list[int]],
    budget: Budget | None = None, matrix: NDArray[np.float64] | None = None,
) -> list[int]:
    n = len(tour)
    eps = improvement_threshold(xy)
    X, Y = xy[:, 0].tolist(), xy[:, 1].tolist()
    hypot = math.hypot
    if matrix is not None:
        item = np.asarray(matrix, dtype=float).item

        def dist(a: int, b: int) -> float:
            return item(a, b)
    else:
        def dist(a: int, b: int) -> float:
            return hypot(X[a] - X[b], Y[a] - Y[b])

    pos = [0] * n
    for p, c in enumerate(tour):
        pos[c] = p

    def reindex(lo: int, hi: int) -> None:
        for p in range(lo, hi + 1):
            pos[tour[p]] = p

    def reverse_path(first: int, last: int) -> None:
        # Reverse the forward path first..last, or (same cycle) its complement.
        i, j = pos[first], pos[last]
        if i > j:
            i, j = j + 1, i - 1
        if i < j:
            tour[i : j + 1] = tour[i : j + 1][::-1]
            reindex(i, j)

    queue = deque(tour)
    queued = [True] * n

    def wake(*nodes: int) -> None:
        for v in nodes:
            if not queued[v]:
                queued[v] = True
                queue.append(v)

    def two_opt(a: int) -> bool:
        pa = pos[a]
        for forward in (True, False):
            b = tour[(pa + 1) % n] if forward else tour[pa - 1]
            d_ab = dist(a, b)
            for c in neighbours[a]:
                d_ac = dist(a, c)
                if d_ac >= d_ab:
                    break
                pc = pos[c]
                d = tour[(pc + 1) % n] if forward else tour[pc - 1]
                if c == b or d == a:
                    continue
                if d_ac + dist(b, d) - d_ab - dist(c, d) < -eps:
                    if forward:
                        reverse_path(b, c)  # ... a c ... b d ...
                    else:
                        reverse_path(a, d)  # ... b d ... a c ...
                    wake(a, b, c, d)
                    return True
        return False

    def or_opt(a: int) -> bool:
        p = pos[a]
        for seg_len in (1, 2, 3):
            if p + seg_len > n or n < seg_len + 3:
                break
            segment = tour[p : p + seg_len]
            first, last = segment[0], segment[-1]
            prev, nxt = tour[p - 1], tour[(p + seg_len) % n]
            gain = dist(prev, first) + dist(last, nxt) - dist(prev, nxt)
            if gain <= eps:
                continue
            for end in (first, last):
                for c in neighbours[end]:
                    if dist(end, c) >= gain:
                        break
                    if c in segment:
                        continue
                    pc = pos[c]
                    for x, y in ((c, tour[(pc + 1) % n]), (tour[pc - 1], c)):
                        if x in segment or y in segment:
                            continue
                        d_xy = dist(x, y)
                        plain = dist(x, first) + dist(last, y) - d_xy
                        flipped = dist(x, last) + dist(first, y) - d_xy
                        if min(plain, flipped) - gain < -eps:
                            del tour[p : p + seg_len]
                            q = tour.index(x, max(0, pos[x] - seg_len), pos[x] + 1)
                            tour[q + 1 : q + 1] = segment if plain <= flipped else segment[::-1]
                            reindex(min(p, q), max(p + seg_len, q + seg_len + 1) - 1)
                            wake(prev, nxt, x, y, first, last)
                            return True
        return False

    steps = 0
    while queue:
        steps += 1
        if budget is not None and steps % 512 == 0 and budget.exhausted():
            break
        a = queue.popleft()
        queued[a] = False
        if two_opt(a) or or_opt(a):
            wake(a)
    return tour
