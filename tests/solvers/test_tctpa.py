"""TCTPA: the tree cover's guarantees, against brute force, and its plans."""

import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import minimum_spanning_tree

from earlybird.check import check_plan
from earlybird.model.generate import generate_scenario
from earlybird.solvers.tctpa import min_max_tree_cover, rooted_tree_cover, solve_tctpa
from tests.conftest import make_scenario, random_scenario


def _instance(seed, n=6, k=2, hover=0.0):
    rng = np.random.default_rng(seed)
    xy = np.vstack([rng.uniform(0, 100, size=(n, 2)), rng.uniform(0, 100, size=(k, 2))])
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    return d, np.full(n, hover), np.arange(n, n + k)


def _tree_weight(edges, targets, edge_w, node_w):
    return sum(edge_w[a, b] for a, b in edges) + node_w[targets].sum()


def _check_cover(cover, edge_w, node_w, roots):
    n = len(node_w)
    flat = sorted(t for ts in cover.targets for t in ts)
    assert flat == list(range(n))  # every target in exactly one tree
    for r, (targets, edges) in enumerate(zip(cover.targets, cover.edges, strict=True)):
        # a connected tree that contains its root and its targets
        vertices = {n + r} | set(targets) | {x for e in edges for x in e}
        assert len(edges) == len(vertices) - 1
        adjacency = {v: set() for v in vertices}
        for a, b in edges:
            adjacency[a].add(b)
            adjacency[b].add(a)
        seen, stack = {n + r}, [n + r]
        while stack:
            for w in adjacency[stack.pop()] - seen:
                seen.add(w)
                stack.append(w)
        assert seen == vertices
        assert _tree_weight(edges, targets, edge_w, node_w) <= 4 * cover.bound + 1e-9
        assert np.isclose(cover.weights[r], _tree_weight(edges, targets, edge_w, node_w))


def _brute_force_min_max(edge_w, node_w, roots):
    n, k = len(node_w), len(roots)
    best = np.inf
    for assign in itertools.product(range(k), repeat=n):
        worst = 0.0
        for r in range(k):
            members = [i for i in range(n) if assign[i] == r]
            verts = [int(roots[r]), *members]
            tree = minimum_spanning_tree(np.maximum(edge_w[np.ix_(verts, verts)], 1e-12)).sum()
            worst = max(worst, tree + node_w[members].sum())
        best = min(best, worst)
    return best


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("hover", [0.0, 7.0])
def test_cover_is_a_4_approximation_of_brute_force(seed, hover):
    edge_w, node_w, roots = _instance(seed, n=6, k=2 + seed % 2, hover=hover)
    cover = min_max_tree_cover(edge_w, node_w, roots)
    _check_cover(cover, edge_w, node_w, roots)
    opt = _brute_force_min_max(edge_w, node_w, roots)
    assert cover.bound <= opt * (1 + 2e-3)  # every B >= OPT is accepted
    assert cover.weights.max() <= 4 * opt * (1 + 2e-3)


def test_every_guess_above_the_optimum_is_accepted():
    edge_w, node_w, roots = _instance(3, n=6, k=2)
    opt = _brute_force_min_max(edge_w, node_w, roots)
    for factor in (1.0, 1.3, 2.0, 5.0):
        cover = rooted_tree_cover(edge_w, node_w, roots, opt * factor + 1e-9)
        assert cover is not None
        _check_cover(cover, edge_w, node_w, roots)


def test_cover_with_many_clone_roots_at_few_depots():
    rng = np.random.default_rng(5)
    n = 80
    depots = np.array([[20.0, -5.0], [80.0, -5.0]])
    xy = np.vstack([rng.uniform(0, 100, size=(n, 2)), np.repeat(depots, 6, axis=0)])
    edge_w = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    node_w = np.full(n, 3.0)
    roots = np.arange(n, n + 12)
    cover = min_max_tree_cover(edge_w, node_w, roots)
    _check_cover(cover, edge_w, node_w, roots)


@pytest.mark.parametrize("preset", ["paper", "fig1", "fig12"])
def test_plans_on_every_preset_pass_the_checker(preset):
    s = generate_scenario(preset, seed=2, targets=90)
    result = solve_tctpa(s)
    assert check_plan(s, result.plan).ok
    m = result.plan.metrics
    assert m.total_coverage + result.plan.extras["dropped"] == s.num_targets


def test_most_targets_order_puts_the_largest_flights_first():
    s = generate_scenario("paper", seed=4, targets=150)
    for rounds in solve_tctpa(s).plan.tours:
        sizes = [len(f) for f in rounds]
        assert sizes == sorted(sizes, reverse=True)


def test_split_flies_what_the_battery_cuts_in_later_rounds():
    # Battery small against the trees: plain TCTPA drops targets, --split
    # covers at least as many as long as rounds are left.
    s = generate_scenario("paper", seed=1, targets=120, battery=2600.0, rounds=30)
    plain, split = solve_tctpa(s), solve_tctpa(s, split=True)
    assert plain.plan.extras["dropped"] > 0
    assert split.plan.metrics.total_coverage > plain.plan.metrics.total_coverage
    assert check_plan(s, split.plan).ok


def test_unreachable_targets_are_left_out_and_reported():
    s = make_scenario([(1, 0), (2, 0), (500, 0)], [(0, 0)], battery=10.0, rounds=2)
    plan = solve_tctpa(s).plan
    assert plan.extras["unreachable"] == ["t3"] and check_plan(s, plan).ok


def test_deterministic():
    s = random_scenario(3, targets=30, drones=3)
    assert solve_tctpa(s).plan.tours == solve_tctpa(s).plan.tours


def test_depots_far_from_a_short_tree_are_covered():
    """Regression: the first guess B must hold the edge to the depot (it was
    the tree's weight alone, so a far depot failed an internal assertion)."""
    from earlybird.model.scenario import Drone, Scenario, Target

    s = Scenario(drones=(Drone("far", (20.0, 0.0), 1e4, 10.0),),
                 targets=tuple(Target(f"t{k}", (10.0 + k, 10.0)) for k in range(4)), rounds=2)
    result = solve_tctpa(s)
    assert result.objective == 8.0  # all four in round 1 (w = 2)


def test_a_graph_too_large_is_refused_before_it_is_built(monkeypatch):
    from earlybird.solvers import tctpa

    monkeypatch.setattr(tctpa, "MAX_NODES", 50)
    s = generate_scenario("fig1", seed=1, targets=60)
    with pytest.raises(ValueError, match=r"-a tctpa: its graph would have \d+ nodes .* at most 50"):
        solve_tctpa(s)


def test_the_time_limit_and_ctrl_c_stop_the_bisection_with_a_valid_cover(monkeypatch):
    from earlybird import stopping
    from earlybird.model.plan import Status

    s = generate_scenario("paper", seed=1, targets=300)
    calls = []
    real = rooted_tree_cover

    def counted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            stopping._INTERRUPTED.set()  # as the first Ctrl-C does
        return real(*args, **kwargs)

    from earlybird.solvers import tctpa

    monkeypatch.setattr(tctpa, "rooted_tree_cover", counted)
    try:
        result = solve_tctpa(s)
    finally:
        stopping._INTERRUPTED.clear()
    assert result.status is Status.INTERRUPTED and len(calls) == 3  # stopped at once
    assert check_plan(s, result.plan).ok  # a valid plan from the cover accepted so far
    timed = solve_tctpa(s, time_limit=0.01)
    assert timed.status is Status.TIME_LIMIT and check_plan(s, timed.plan).ok


def test_the_tree_cover_starts_no_guess_it_cannot_finish():
    # a budget with less time left than one guess took: the first cover, at once
    from earlybird.solvers import tctpa
    from earlybird.stopping import Budget

    s = random_scenario(2, targets=40, drones=2, rounds=3)
    reach = np.flatnonzero(s.reachable.any(axis=0))
    stops = np.concatenate([reach, s.num_targets + np.repeat(np.arange(2), 3)])
    edge, node = tctpa._weights(s, stops, s.hover_s[reach])
    roots = np.arange(len(reach), len(stops))
    full = tctpa.min_max_tree_cover(edge, node, roots)
    budget = Budget(3600.0)
    budget.left = lambda: 0.0  # (no time at all for a second guess)
    first = tctpa.min_max_tree_cover(edge, node, roots, budget=budget)
    assert first.bound >= full.bound and sorted(t for ts in first.targets for t in ts) == list(
        range(len(reach)))


def test_a_tree_too_large_for_the_matching_is_doubled():
    from earlybird.solvers import tctpa

    rng = np.random.default_rng(0)
    n = 2 * tctpa.MATCHING_LIMIT + 10
    xy = rng.uniform(0, 100, (n + 1, 2))
    weights = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    star = [(n, v) for v in range(n)]  # every target a leaf: n odd vertices
    tour = tctpa.tree_to_tour(n, star, set(range(n)), weights, "christofides")
    assert tour == tctpa.tree_to_tour(n, star, set(range(n)), weights, "double")
