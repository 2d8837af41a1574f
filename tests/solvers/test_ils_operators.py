"""The ils kernels' route operators, each against a brute-force oracle: the
same targets afterwards, the route's metres and legs what they recompute to,
and no improving move of the operator's own neighbourhood left (straight legs
and a directed matrix, as in wind; routes that come home and routes that end
at a landing point)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from earlybird.solvers import _ils_kernels as K

EPS = 1e-9


def _instance(seed: int, n: int, directed: bool, open_end: bool = False):
    """n targets, one depot (node n) and, ``open_end``, a landing point (node
    n + 1); a directed matrix, or None (straight). Returns (x, y, m, n, dn):
    dn is the route's (start, end) nodes."""
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(0, 100, n + 2), rng.uniform(0, 100, n + 2)
    m = None
    if directed:  # a wind-like asymmetry: legs eastwards cost more
        straight = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
        m = straight * (1.0 + 0.3 * np.sign(x[None, :] - x[:, None]))
    return x, y, m, n, (n, n + 1 if open_end else n)


def _length(route, x, y, m, dn):
    if not route:
        return 0.0  # not flown
    nodes = [dn[0], *route, dn[1]]
    legs = list(itertools.pairwise(nodes))
    if m is None:
        return sum(float(np.hypot(x[a] - x[b], y[a] - y[b])) for a, b in legs)
    return sum(float(m[a, b]) for a, b in legs)


def _state(route, n):
    nodes = np.zeros((1, n + 1), dtype=np.int64)
    nodes[0, : len(route)] = route
    length = np.array([len(route)], dtype=np.int64)
    where = np.full(n, -1, dtype=np.int64)
    where[list(route)] = 0
    return nodes, length, np.zeros(1), np.zeros(1), where, np.zeros((1, n + 2))


def _consistent(nodes, length, rdist, edge, x, y, m, dn):
    """rdist and every edge as recomputed from the nodes."""
    route = list(nodes[0, : length[0]])
    check = edge.copy()
    total = K.route_edges(nodes, length, check, 0, x, y, m, dn)
    assert rdist[0] == pytest.approx(_length(route, x, y, m, dn), rel=1e-9, abs=1e-9)
    assert total == pytest.approx(rdist[0], rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(edge[0, : length[0] + 1], check[0, : length[0] + 1], rtol=1e-9)
    return route


@pytest.mark.parametrize("open_end", [False, True])
@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_two_opt_leaves_no_improving_reversal(seed, directed, open_end):
    x, y, m, n, dn = _instance(seed, 12, directed, open_end)
    start = list(np.random.default_rng(seed + 10).permutation(n))
    nodes, length, rdist, rhover, where, edge = _state(start, n)
    K.two_opt(nodes, length, rdist, edge, 0, x, y, m, dn, EPS)
    route = _consistent(nodes, length, rdist, edge, x, y, m, dn)
    assert sorted(route) == sorted(start)
    assert rdist[0] <= _length(start, x, y, m, dn) + 1e-9
    for i, j in itertools.combinations(range(len(route)), 2):  # every segment reversal
        other = route[:i] + route[i:j + 1][::-1] + route[j + 1:]
        assert _length(other, x, y, m, dn) >= rdist[0] - 1e-6, (i, j)


@pytest.mark.parametrize("open_end", [False, True])
@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_or_opt_leaves_no_improving_segment_move(seed, directed, open_end):
    x, y, m, n, dn = _instance(seed, 11, directed, open_end)
    start = list(np.random.default_rng(seed + 20).permutation(n))
    nodes, length, rdist, rhover, where, edge = _state(start, n)
    K.or_opt(nodes, length, rdist, edge, 0, x, y, m, dn, EPS)
    route = _consistent(nodes, length, rdist, edge, x, y, m, dn)
    assert sorted(route) == sorted(start)
    assert rdist[0] <= _length(start, x, y, m, dn) + 1e-9
    n = len(route)
    for seg in (1, 2, 3):  # every segment of 1-3 targets, moved anywhere, either way round
        for p in range(n - seg + 1):
            piece, rest = route[p:p + seg], route[:p] + route[p + seg:]
            for at in range(len(rest) + 1):
                for part in (piece, piece[::-1]):
                    other = rest[:at] + part + rest[at:]
                    assert _length(other, x, y, m, dn) >= rdist[0] - 1e-6, (seg, p, at)


@pytest.mark.parametrize("open_end", [False, True])
@pytest.mark.parametrize("directed", [False, True])
def test_best_position_and_insert_at_add_the_cheapest_detour(directed, open_end):
    x, y, m, n, dn = _instance(5, 9, directed, open_end)
    route = [3, 0, 7, 5, 1]
    hover = np.arange(n, dtype=float) + 1.0
    nodes, length, rdist, rhover, where, edge = _state(route, n)
    rdist[0] = K.route_edges(nodes, length, edge, 0, x, y, m, dn)
    rhover[0] = hover[route].sum()
    for i in (2, 8):
        before = list(nodes[0, : length[0]])
        delta, p = K.best_position(nodes, length, edge, 0, i, x, y, m, dn)
        costs = [_length(before[:k] + [i] + before[k:], x, y, m, dn)
                 for k in range(len(before) + 1)]
        assert p == int(np.argmin(costs))
        assert delta == pytest.approx(min(costs) - _length(before, x, y, m, dn), rel=1e-9)
        K.insert_at(nodes, length, rdist, rhover, where, edge, 0, p, i, delta, hover, x, y, m, dn)
        after = _consistent(nodes, length, rdist, edge, x, y, m, dn)
        assert after == before[:p] + [i] + before[p:] and where[i] == 0
        assert rhover[0] == pytest.approx(hover[after].sum())


@pytest.mark.parametrize("open_end", [False, True])
@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize(("p", "q"), [(0, 1), (0, 3), (2, 4), (4, 6), (0, 6)])
def test_remove_span_shortcuts_the_removed_targets(directed, p, q, open_end):
    x, y, m, n, dn = _instance(7, 8, directed, open_end)
    route = [4, 1, 6, 0, 2, 7]
    hover = np.linspace(1.0, 2.0, n)
    nodes, length, rdist, rhover, where, edge = _state(route, n)
    rdist[0] = K.route_edges(nodes, length, edge, 0, x, y, m, dn)
    rhover[0] = hover[route].sum()
    K.remove_span(nodes, length, rdist, rhover, where, edge, 0, p, q, x, y, m, dn, hover)
    after = _consistent(nodes, length, rdist, edge, x, y, m, dn)
    assert after == route[:p] + route[q:]
    assert all(where[t] == -1 for t in route[p:q]) and all(where[t] == 0 for t in after)
    assert rhover[0] == pytest.approx(hover[after].sum() if after else 0.0, abs=1e-12)


def test_objective_counts_weighted_values_and_linear_energy():
    """W(N) = sum of value x round weight over the routes' targets; energy
    = hover_cost[u] x hover + distance_cost[u] x metres for non-empty routes."""
    n_rounds = 2
    nodes = np.array([[0, 1, 0], [2, 0, 0], [0, 0, 0], [3, 0, 0]], dtype=np.int64)
    length = np.array([2, 1, 0, 1], dtype=np.int64)  # routes r = u * N + n
    rdist, rhover = np.array([10.0, 20.0, 99.0, 5.0]), np.array([1.0, 2.0, 99.0, 3.0])
    values, weights = np.array([1.0, 2.0, 4.0, 8.0]), np.array([2.0, 1.0])
    covered, energy = K.objective(length, rdist, rhover, nodes, values, weights, n_rounds,
                                  np.array([1.0, 10.0]), np.array([0.5, 2.0]))
    assert covered == (1 + 2) * 2 + 4 * 1 + 8 * 1
    assert energy == pytest.approx((1 + 0.5 * 10) + (2 + 0.5 * 20) + (30 + 2 * 5))


@pytest.mark.parametrize("directed", [False, True])
def test_an_open_route_s_first_target_costs_the_way_out_and_on_to_the_landing_point(directed):
    """An empty route is not flown (0 metres); its first target costs the leg
    out and the leg on to where the route ends; emptied again, 0."""
    x, y, m, n, dn = _instance(3, 6, directed, open_end=True)
    hover = np.ones(n)
    nodes, length, rdist, rhover, where, edge = _state([], n)
    assert K.route_edges(nodes, length, edge, 0, x, y, m, dn) == 0.0
    delta, p = K.best_position(nodes, length, edge, 0, 4, x, y, m, dn)
    assert p == 0 and delta == pytest.approx(_length([4], x, y, m, dn))
    K.insert_at(nodes, length, rdist, rhover, where, edge, 0, p, 4, delta, hover, x, y, m, dn)
    _consistent(nodes, length, rdist, edge, x, y, m, dn)
    K.remove_span(nodes, length, rdist, rhover, where, edge, 0, 0, 1, x, y, m, dn, hover)
    assert length[0] == 0 and rdist[0] == pytest.approx(0.0, abs=1e-12)
