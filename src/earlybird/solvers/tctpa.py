"""TCTPA: Kim et al.'s tree-cover planner, adapted to battery-limited rounds.

Source: Kim, Xue, Li, Zhu, Wang, Tokuta, "On Theoretical Trajectory Planning
of Multiple Drones To Minimize Latency in Search-and-Reconnaissance
Operations", IEEE Trans. Mobile Computing 16(11), 2017,
DOI 10.1109/TMC.2017.2689013, as adapted in Sec. V-C of the earlybird
paper. Its core is the rooted min-max tree cover of Even, Garg, Koenemann,
Ravi and Sinha, "Min-max tree covers of graphs", Oper. Res. Letters 32(4),
2004, DOI 10.1016/j.orl.2003.11.010 (a 4-approximation).

Weights. The graph is complete over the depots and the targets. An edge
weighs the energy of flying it with no hover, E(l, 0) - E(0, 0); a target
weighs its hover energy, E(0, h) - E(0, 0), as a node weight; a tree weighs
its edges plus its targets. With the linear model this is b * metres and
a * hover_s, so a closed tour flown around a tree (twice its edges plus
its hovers) costs at most twice the tree's weight.

Adaptation (Sec. V-C): N |U| roots, N clones of each drone at its depot;
each clone's tree becomes one closed flight and drone u flies one of its
clones' flights per round. Flights longer than the battery are flown in
order until going on and returning would exceed it; the rest stays
uncovered (reported as ``dropped``), or, with ``split=True``, the rest is
flown in the drone's next rounds while it has rounds left.

Complexity: O(log(W / eps)) tree-cover attempts, each a minimum spanning
tree over the complete graph (dense Prim, O(|Psi|^2)), linear-time
splitting and an assignment of at most N |U| pieces to N |U| roots. Of the
perfect matchings of pieces to roots within distance B, the one with the
shortest total attachment is taken (deterministic, and it spreads the
pieces over the depots near them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError
from earlybird.model.distances import finite_lengths
from earlybird.model.mission import released_only
from earlybird.model.plan import Result, Status
from earlybird.model.scenario import Scenario
from earlybird.solvers._result import solver_result
from earlybird.solvers.params import TctpaParams
from earlybird.stopping import UNLIMITED, Budget

Edge = tuple[int, int]

ROUND_ORDERS = ("most-targets", "built")


@dataclass(frozen=True)
class TreeCover:
    """A rooted tree cover: for each root, its targets and its tree's edges.

    Vertices are numbered targets 0..n-1, then roots n..n+k-1.
    """

    bound: float
    """B, the guess the cover was built with; every tree weighs <= 4 B."""
    targets: list[list[int]]
    edges: list[list[Edge]]
    weights: NDArray[np.float64]


MAX_NODES = 12_000
"""The largest graph (targets + clone roots) the baseline builds: its dense
distance matrices grow with the square (about 3.2 GiB at this size)."""


def _weights(scenario: Scenario, stops: NDArray[np.intp], nodes: NDArray[np.float64]
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Edge weights (energy of flying each pair of the nodes ``stops`` of
    :attr:`Scenario.legs`) and node weights (hover energy)."""
    drone = scenario.drones[0]
    energy = scenario.energy
    if scenario.windy:  # a tree edge costs a leg's worst direction, round and member
        costs = scenario.wind_costs
        matrix = costs.drone_worst_energy(0, stops[:, None], stops[None, :])
        edge = finite_lengths(np.maximum(matrix, matrix.T), len(stops))
        return np.asarray(edge, dtype=float), costs.drone_hover_rate(0) * np.asarray(nodes, float)
    base = float(energy.tour_energy(0.0, 0.0, drone))
    # restricted airspace: a leg no path joins is never a tree edge
    if scenario.legs.restricted:
        dist = finite_lengths(scenario.legs.rows(stops, stops), len(stops))
    else:  # straight: scipy's C loop (a tree is only a construction: the checker has the
        from scipy.spatial.distance import cdist  # last word on every leg it flies)

        points = scenario.legs.points[stops]
        dist = cdist(points, points)
    coefficients = getattr(energy, "linear_coefficients", None)
    if coefficients is not None:  # b * metres, in place (no temporaries of n^2)
        dist *= float(coefficients(drone)[1])
        edge = dist
    else:
        edge = np.asarray(energy.tour_energy(dist, 0.0, drone), dtype=float) - base
    node = energy.tour_energy(np.zeros_like(nodes), nodes, drone) - base
    return np.asarray(edge, dtype=float), np.asarray(node, dtype=float)


def rooted_tree_cover(edge_w: NDArray[np.float64], node_w: NDArray[np.float64],
                      roots: NDArray[np.intp], bound: float) -> TreeCover | None:
    """Even et al.'s procedure for one guess B; None when B is too small.

    ``edge_w`` is the complete graph's weight matrix over targets and then
    roots (in that order, roots given by their row in it), ``node_w`` the
    targets' node weights (roots weigh 0).
    """
    n = len(node_w)
    k = len(roots)
    if (node_w > bound).any():
        return None
    # 1-2. Edges <= B; roots contracted into one node s (index n); MST.
    to_roots = edge_w[np.ix_(roots, np.arange(n))]  # (k, n)
    nearest_root = np.argmin(to_roots, axis=0)
    tree_parent = _prim_from_contracted_roots(edge_w[:n, :n], to_roots.min(axis=0), bound)
    if tree_parent is None:  # some target not connected to any root
        return None
    adjacency: list[list[int]] = [[] for _ in range(n + k)]
    for t, p in enumerate(tree_parent.tolist()):
        # un-contract: an edge to s goes to the nearest root
        a = p if p < n else n + int(nearest_root[t])
        adjacency[a].append(t)
        adjacency[t].append(a)

    def weight(a: int, b: int) -> float:
        ra = a if a < n else int(roots[a - n])
        rb = b if b < n else int(roots[b - n])
        return float(edge_w[ra, rb])

    node = np.concatenate([node_w, np.zeros(k)])
    # 3. Split every root's tree into pieces of weight in [B, 2B) and a residual < B.
    parent = np.full(n + k, -1)
    order: list[int] = []
    for r in range(n, n + k):
        parent[r] = r
        stack = [r]
        while stack:
            v = stack.pop()
            order.append(v)
            for c in adjacency[v]:
                if parent[c] == -1:
                    parent[c] = v
                    stack.append(c)
    sub = node.copy()
    for v in reversed(order):
        p = int(parent[v])
        if p != v:
            sub[p] += sub[v] + weight(p, v)
    alive = np.ones(n + k, dtype=bool)
    children: list[list[int]] = [[c for c in adjacency[v] if parent[c] == v]
                                 for v in range(n + k)]
    pieces: list[tuple[list[int], list[Edge], float]] = []  # own targets, edges, weight

    def collect(top: int) -> tuple[list[int], list[Edge]]:
        members, edges, stack = [], [], [top]
        while stack:
            v = stack.pop()
            members.append(v)
            alive[v] = False
            for c in children[v]:
                if alive[c]:
                    edges.append((v, c))
                    stack.append(c)
        return members, edges

    def detach(v: int, amount: float) -> None:
        while True:
            p = int(parent[v])
            if p == v:
                return
            sub[p] -= amount
            v = p

    for v in reversed(order):
        while alive[v] and sub[v] >= bound:
            branches = [(c, weight(v, c) + sub[c]) for c in children[v] if alive[c]]
            if sum(w for _, w in branches) < bound:
                # v's own hover tips it over B: cut v's whole subtree (v is a target).
                members, edges = collect(v)
                pieces.append((members, edges, float(sub[v])))
                detach(v, sub[v] + weight(int(parent[v]), v))
                sub[v] = 0.0
                break
            heavy = [(c, w) for c, w in branches if w >= bound]
            group = [heavy[0]] if heavy else []
            if not group:
                total = 0.0
                for c, w in branches:
                    group.append((c, w))
                    total += w
                    if total >= bound:
                        break
            members, edges, piece_w = [], [], 0.0
            for c, w in group:
                m, e = collect(c)
                members += m
                edges += e + [(v, c)]
                piece_w += w
            pieces.append((members, edges, piece_w))
            sub[v] -= piece_w
            detach(v, piece_w)
    # 4. More pieces than roots: B is too small.
    if len(pieces) > k:
        return None
    # 5. Match pieces to roots within distance B of them.
    tree_targets = [[v for v in _component(r, children, alive) if v < n]
                    for r in range(n, n + k)]
    tree_edges: list[list[Edge]] = [
        [(a, b) for a in _component(r, children, alive) for b in children[a] if alive[b]]
        for r in range(n, n + k)]
    weights = np.array([sub[r] for r in range(n, n + k)])
    if pieces:
        reach = np.zeros((len(pieces), k), dtype=bool)
        attach = np.zeros((len(pieces), k), dtype=np.intp)
        distance = np.zeros((len(pieces), k))
        for j, (members, piece_edges, _) in enumerate(pieces):
            verts = sorted({x for e in piece_edges for x in e} | set(members))
            real = [x if x < n else int(roots[x - n]) for x in verts]
            d = edge_w[np.ix_(roots, np.asarray(real, dtype=np.intp))]  # (k, |verts|)
            distance[j] = d.min(axis=1)
            reach[j] = distance[j] <= bound
            attach[j] = np.asarray(verts)[np.argmin(d, axis=1)]
        # Of all perfect matchings of the pieces, the one with the shortest
        # attachments (deterministic, and it spreads pieces over the depots
        # near them instead of the first roots in index order).
        cost = np.where(reach, distance, 1e3 * (distance.max() + 1) * len(pieces))
        from scipy.optimize import linear_sum_assignment  # 1.6 s to import: only here

        rows, cols = linear_sum_assignment(cost)
        if not reach[rows, cols].all():
            return None
        match = np.empty(len(pieces), dtype=np.intp)
        match[rows] = cols
        # 6. Each matched root takes the path (one edge) to its piece and the piece.
        for j, r in enumerate(match.tolist()):
            members, piece_edges, piece_w = pieces[j]
            own = set(_component(n + r, children, alive))
            hub = {x for e in piece_edges for x in e} - set(members)
            tree_targets[r] += [v for v in members if v < n]
            tree_edges[r] += piece_edges
            weights[r] += piece_w
            if not hub & own:  # a piece cut from r's own tree is attached already
                a = int(attach[j, r])
                tree_edges[r].append((n + r, a))
                weights[r] += weight(n + r, a)
    return TreeCover(bound=bound, targets=tree_targets, edges=tree_edges, weights=weights)


def _prim_from_contracted_roots(target_w: NDArray[np.float64], root_w: NDArray[np.float64],
                                bound: float) -> NDArray[np.intp] | None:
    """Prim's MST on the graph of edges <= ``bound``, grown from the contracted root.

    Returns each target's parent (n: the contracted root), or None when some
    target cannot be reached. Dense O(n^2), vectorised per step.
    """
    n = len(root_w)
    key = np.where(root_w <= bound, root_w, np.inf)
    parent = np.full(n, n, dtype=np.intp)
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        v = int(np.argmin(np.where(done, np.inf, key)))
        if not np.isfinite(key[v]) or done[v]:
            return None
        done[v] = True
        row = target_w[v]
        better = (row <= bound) & (row < key) & ~done
        key[better] = row[better]
        parent[better] = v
    return parent


def _component(root: int, children: list[list[int]], alive: NDArray[np.bool_]) -> list[int]:
    out, stack = [], [root]
    while stack:
        v = stack.pop()
        out.append(v)
        stack.extend(c for c in children[v] if alive[c])
    return out


def min_max_tree_cover(edge_w: NDArray[np.float64], node_w: NDArray[np.float64],
                       roots: NDArray[np.intp], rel_tol: float = 1e-3,
                       budget: Budget = UNLIMITED) -> TreeCover:
    """Bisection on B for the smallest guess the procedure accepts.

    Every B >= OPT (the optimal min-max tree weight) is accepted (Even et
    al. 2004), so the bisection ends with B < OPT + tolerance, and every
    tree weighs <= 4 B: a 4-approximation. When ``budget`` runs out the
    bisection stops at the smallest guess accepted so far (a valid cover,
    with a weaker guarantee).
    """
    n = len(node_w)
    # The whole graph as one tree: every target, its spanning tree and the
    # cheapest edge to a root (min with initial 0 was always 0: B then fell
    # short whenever the depots lay farther than the tree's length).
    to_root = edge_w[np.ix_(roots, np.arange(n))].min(axis=0) if len(roots) else np.zeros(n)
    # (the spanning tree with the roots contracted: dense Prim, O(n^2) in numpy; scipy's
    # minimum_spanning_tree sorts every edge of the dense graph: 79 s at 11,000)
    parent = _prim_from_contracted_roots(edge_w[:n, :n], to_root, np.inf)
    tree = 0.0
    if parent is not None and n:
        own = parent < n
        tree = float(edge_w[np.flatnonzero(own), parent[own]].sum() + to_root[~own].sum())
    hi = float(node_w.sum() + tree) + 1.0
    started = time.perf_counter()
    best = rooted_tree_cover(edge_w, node_w, roots, hi)
    assert best is not None, "the whole graph as one tree is always accepted"
    step = time.perf_counter() - started  # one guess's time: none started that cannot end
    lo = 0.0
    while hi - lo > rel_tol * hi and not budget.exhausted():
        left = budget.left()
        if left is not None and left < step:
            break
        mid = (lo + hi) / 2
        started = time.perf_counter()
        cover = rooted_tree_cover(edge_w, node_w, roots, mid)
        step = time.perf_counter() - started
        if cover is None:
            lo = mid
        else:
            hi, best = mid, cover
    return best


MATCHING_LIMIT = 200
"""Most odd-degree vertices a tree's Christofides matching takes (:func:`tree_to_tour`)."""


def tree_to_tour(root: int, edges: list[Edge], keep: set[int], edge_w: NDArray[np.float64],
                 method: str = "christofides") -> list[int]:
    """A closed walk around the tree from ``root``, keeping the ``keep`` vertices.

    ``christofides``: the tree plus a minimum-weight perfect matching on its
    odd-degree vertices, an Euler circuit, shortcut; beyond
    :data:`MATCHING_LIMIT` odd vertices (networkx's blossom is cubic: a
    tree of 3,861 targets would take minutes) the doubled tree instead.
    ``double``: the tree's depth-first preorder (the doubled tree, shortcut).
    """
    import networkx as nx

    if not keep:
        return []
    graph = nx.MultiGraph()
    graph.add_node(root)
    graph.add_edges_from(edges)
    if method == "christofides":
        odd = [v for v, d in graph.degree() if d % 2]
        if len(odd) > MATCHING_LIMIT:
            return tree_to_tour(root, edges, keep, edge_w, "double")
        if odd:
            complete = nx.Graph()
            complete.add_weighted_edges_from(
                (a, b, float(edge_w[a, b])) for i, a in enumerate(odd) for b in odd[i + 1:])
            graph.add_edges_from(nx.min_weight_matching(complete))
        walk = [u for u, _ in nx.eulerian_circuit(graph, source=root)] if edges else [root]
    elif method == "double":
        walk = list(nx.dfs_preorder_nodes(nx.Graph(graph), source=root))
    else:
        raise ValueError(f"unknown tour method {method!r} (known: christofides, double)")
    seen: set[int] = set()
    tour = []
    for v in walk:
        if v in keep and v not in seen:
            seen.add(v)
            tour.append(v)
    return tour


def solve_tctpa(
    scenario: Scenario,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    round_order: str = "most-targets",
    split: bool = False,
    tour: str = "christofides",
) -> Result:
    """TCTPA with N |U| clone roots (Sec. V-C), a 4-approximate min-max tree cover.

    Parameters
    ----------
    round_order
        How a drone's clone flights are ordered over its rounds:
        ``"most-targets"`` (default; most targets first, the order most
        favourable to the baseline under early-coverage metrics) or
        ``"built"`` (clone order as the cover produced them).
    split
        Fly what does not fit the battery in the drone's next rounds instead
        of dropping it.
    tour
        ``"christofides"`` or ``"double"``: how a tree becomes a flight.
    """
    TctpaParams(round_order=round_order, split=split, tour=tour)  # raises on a bad value
    if round_order not in ROUND_ORDERS:
        raise ValueError(f"unknown round order {round_order!r} (known: most-targets, built)")
    budget = Budget(time_limit)
    t0 = budget.start
    n_rounds, n_drones = scenario.rounds, scenario.num_drones
    # the targets some drone can fly to and back directly (its flights are cut
    # from trees into out-and-back trips: in wind a target only a longer flight
    # reaches would make a piece no drone can fly)
    round_trip = scenario.round_trip_reachable
    reachable = np.flatnonzero(round_trip.any(axis=0))
    n = len(reachable)
    roots_per_drone = n_rounds
    # Drones that reach nothing (walled in by no-fly zones) get no roots.
    active = np.flatnonzero(round_trip.any(axis=1))
    if n == 0:  # nothing any drone can reach: the empty plan
        return solver_result(
            scenario, [[] for _ in range(n_drones)], solver="tctpa", algorithm="tctpa",
            status=Status.FEASIBLE, runtime_s={"total": time.perf_counter() - t0},
            params={"round_order": round_order, "split": split, "tour": tour},
            extras={"tree_bound": 0.0, "dropped": 0})
    nodes = n + len(active) * roots_per_drone
    if nodes > MAX_NODES:  # its dense graph: refused before it is built
        raise InputError(f"-a tctpa: its graph would have {nodes:,} nodes ({n:,} targets and "
                         f"{len(active)} drones x {roots_per_drone} rounds of clone roots), "
                         f"about {3 * 8 * nodes**2 / 2**30:.3g} GiB of dense matrices; at most "
                         f"{MAX_NODES:,} nodes: use -a ils (or gap)")
    # Roots are clones at their drone's depot, one row each (clone r -> drone
    # active[r // N]): one dense matrix over the targets and the clones
    stops = np.concatenate([reachable, scenario.num_targets
                            + np.repeat(active, roots_per_drone)])
    edge_full, node_w = _weights(scenario, stops, scenario.hover_s[reachable])
    k = len(stops) - n
    cover = min_max_tree_cover(edge_full, node_w, np.arange(n, n + k), budget=budget)
    stopped = budget.exhausted()
    t1 = time.perf_counter()
    flights: list[list[list[int]]] = [[] for _ in range(n_drones)]
    for r in range(k):
        u = int(active[r // roots_per_drone])
        # out of time: the doubled tree (linear) instead of a matching per tree
        method = "double" if stopped or budget.exhausted() else tour
        walk = tree_to_tour(n + r, cover.edges[r], set(cover.targets[r]), edge_full, method)
        flights[u].append([int(reachable[v]) for v in walk])
    dropped: list[int] = []
    tours: list[list[list[int]]] = []
    for u in range(n_drones):
        clone_flights = flights[u]
        if round_order == "most-targets":
            clone_flights = sorted(clone_flights, key=len, reverse=True)
        clone_flights = [f for f in clone_flights if f]
        rounds: list[list[int]] = []
        for flight in clone_flights:
            pieces = _battery_pieces(scenario, u, flight, split)
            for piece in pieces:
                if len(rounds) < n_rounds:
                    rounds.append(piece)
                else:
                    dropped += piece
            dropped += [t for t in flight if not any(t in p for p in pieces)]
        tours.append(rounds)
    if scenario.in_progress:  # the baseline knows no windows: keep what they allow
        tours = released_only(scenario, tours)
    t2 = time.perf_counter()
    status = budget.stop_status() if stopped or budget.exhausted() else Status.FEASIBLE
    return solver_result(
        scenario, tours, solver="tctpa", algorithm="tctpa", status=status,
        runtime_s={"tree_cover": t1 - t0, "tours": t2 - t1, "total": t2 - t0},
        params={"round_order": round_order, "split": split, "tour": tour},
        extras={"tree_bound": cover.bound, "dropped": len(set(dropped))})


def _battery_pieces(scenario: Scenario, drone: int, flight: list[int], split: bool
                    ) -> list[list[int]]:
    """The flight cut where going on and returning would exceed the battery."""
    spec = scenario.drones[drone]
    depot = scenario.depot_node(drone)
    legs = scenario.legs
    if scenario.windy:  # directed leg energies, hovers at the worst member (conservative)
        costs = scenario.wind_costs
        rate = costs.drone_hover_rate(drone)

        def leg(a: int, b: int) -> float:
            return float(costs.drone_worst_energy(drone, a, b))

        def energy_of(legs_total: float, hover_total: float) -> float:
            return rate * hover_total + legs_total
    else:
        def leg(a: int, b: int) -> float:
            return float(legs.between(a, b))

        def energy_of(legs_total: float, hover_total: float) -> float:
            return float(scenario.energy.tour_energy(legs_total, hover_total, spec))
    pieces: list[list[int]] = []
    current: list[int] = []
    distance = hover = 0.0
    position = depot
    for t in flight:
        step = leg(position, t)
        back = leg(t, depot)
        energy = energy_of(distance + step + back, hover + scenario.hover_s[t])
        if energy <= spec.battery:
            current.append(t)
            distance += step
            hover += float(scenario.hover_s[t])
            position = t
            continue
        if current:
            pieces.append(current)
        if not split:
            return pieces
        # Start a new flight at t (reachable: out and back fits the battery).
        current, distance, hover, position = [t], leg(depot, t), float(
            scenario.hover_s[t]), t
    if current:
        pieces.append(current)
    return pieces
