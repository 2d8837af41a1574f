"""The tour LP bound (earlybird.bounds.tour_lp) is valid: never below the
exhaustive optimum on tiny scenarios, nor below any plan a solver returns;
its graph's stubs and its cut separation do what the derivation needs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from earlybird.bounds.all_tours import all_tours_bound
from earlybird.bounds.tour_lp import _broken_cuts, _graph, tour_lp_bound
from earlybird.solvers import SOLVERS, solve
from earlybird.solvers.opt import solve_opt
from tests.conftest import feasible_flights, make_scenario, random_scenario, written_case

CASES = [dict(rounds=1), dict(rounds=2), dict(rounds=3, weights="tc"),
         dict(rounds=2, values=True), dict(rounds=2, heterogeneous=True),
         dict(rounds=3, values=True, heterogeneous=True, weights=(3.0, 2.0, 2.0))]


def _optimum(s):
    """The best W(N) over all plans (every feasible target set per drone and round)."""
    return solve_opt(s, flights=feasible_flights(s)).objective


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(f"{k}{v}" for k, v in c.items()))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_never_below_the_exhaustive_optimum(case, seed):
    s = random_scenario(seed, targets=7, drones=2, **case)
    best = _optimum(s)
    for neighbours in (1, 2, 10):  # few neighbours: most legs are stubs
        bound = tour_lp_bound(s, time_limit=None, neighbours=neighbours)
        assert bound.value >= best - 1e-6, neighbours
        assert bound.value <= all_tours_bound(s).value + 1e-6 or bound.blocks == 0
    assert tour_lp_bound(s, time_limit=1e-9).value >= best - 1e-6  # no time: still a bound


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_never_below_the_optimum_with_zones_windows_and_releases(seed):
    """No-fly leg lengths (the depot legs detour, target legs are at least
    the straight line), a drone that flies only some rounds, late targets."""
    from dataclasses import replace

    from tests.conftest import zoned_scenario

    s = zoned_scenario(seed, targets=8, drones=2, rounds=3)
    drones = (replace(s.drones[0], rounds_available=(2, 3)), *s.drones[1:])
    targets = tuple(replace(t, release_round=1 + k % 3) for k, t in enumerate(s.targets))
    s = replace(s, drones=drones, targets=targets)
    best = _optimum(s)
    assert tour_lp_bound(s, time_limit=None, neighbours=2).value >= best - 1e-6
    assert tour_lp_bound(s, time_limit=None).value >= best - 1e-6


def test_two_clusters_on_either_side_need_two_flights():
    """One drone, a cluster of targets 40 m east of its depot and one 40 m
    west, a battery of 100 m: a flight serves one cluster. The knapsack LP
    charges each target a metre or so and puts both in round 1; the tour LP
    must connect each cluster to the depot (40 m each way) within the
    battery, and with it the bound comes down to where plans are."""
    east = [(40.0 + k, 0.0) for k in range(4)]
    west = [(-40.0 - k, 0.0) for k in range(4)]
    s = make_scenario(east + west, [(0.0, 0.0)], battery=100.0, rounds=2, weights="ac")
    best = _optimum(s)  # 4 targets in round 1 (2 points each), 4 in round 2: 12
    assert best == pytest.approx(12.0)
    knapsack = all_tours_bound(s).value
    tour = tour_lp_bound(s, time_limit=None)
    assert knapsack == pytest.approx(16.0, abs=1e-6)  # everything in round 1
    assert best - 1e-6 <= tour.value <= 13.0
    assert tour.cuts > 0 and tour.stopped == "converged"


def test_one_long_flight_cannot_pool_two_batteries():
    """Two drones of 100 m at one depot, three pairs of targets 45 m out at
    0, 25 and 50 degrees: a flight serves one pair (two neighbouring pairs
    take 109 m), so round 1 serves two. One tour through all three is 129 m,
    within the two batteries together: the budget row per flight (beta
    times the flights, counted by their depot legs) refuses it."""
    pairs = [(r * np.cos(np.radians(a)), r * np.sin(np.radians(a)))
             for a in (0, 25, 50) for r in (45.0, 46.0)]
    s = make_scenario(pairs, [(0.0, 0.0), (0.0, 0.0)], battery=100.0, rounds=2, weights="ac")
    assert _optimum(s) == pytest.approx(10.0)
    assert all_tours_bound(s).value == pytest.approx(12.0, abs=1e-6)
    assert 10.0 - 1e-6 <= tour_lp_bound(s, time_limit=None).value <= 11.0


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 3), st.booleans())
def test_never_below_any_solver(seed, rounds, values):
    s = random_scenario(seed, targets=12, drones=2, rounds=rounds, values=values,
                        heterogeneous=True)
    bound = tour_lp_bound(s, time_limit=10.0, neighbours=3).value
    for method in sorted(SOLVERS):
        assert bound >= solve(s, method, seed=1).objective - 1e-6


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 30), st.integers(1, 6), st.booleans())
def test_a_leg_that_is_not_an_edge_is_at_least_its_two_stubs(seed, m, k, duplicates):
    """The derivation's claim, over every pair: duplicate points included
    (a point need not come first among its own nearest then)."""
    rng = np.random.default_rng(seed)
    xy = rng.integers(0, 6 if duplicates else 1000, size=(m, 2)).astype(float)
    edges, length, stub = _graph(xy, k)
    assert np.all(edges[:, 0] < edges[:, 1])  # each pair once, no loops
    assert len(np.unique(edges, axis=0)) == len(edges)
    np.testing.assert_allclose(length, np.hypot(*(xy[edges[:, 0]] - xy[edges[:, 1]]).T))
    is_edge = np.zeros((m, m), bool)
    is_edge[edges[:, 0], edges[:, 1]] = is_edge[edges[:, 1], edges[:, 0]] = True
    dist = np.hypot(*(xy[:, None] - xy[None, :]).transpose(2, 0, 1))
    for p in range(m):
        for q in range(p + 1, m):
            if not is_edge[p, q]:
                assert dist[p, q] >= stub[p] + stub[q] - 1e-9


def test_the_separation_finds_a_subtour_and_a_thin_connection():
    """Targets 0-1-2 in a triangle of their own (no root edge): a component
    cut. Then 0-1-2 joined to the root by half an edge only: a flow cut."""
    edges = np.array([[0, 1], [1, 2], [0, 2]])
    y = np.ones(3)
    cuts = _broken_cuts(np.ones(3), np.zeros(3), np.zeros(3), y, edges, 3)
    assert len(cuts) == 1 and sorted(cuts[0][0]) == [0, 1, 2]
    # a path 0-1-2 closed through the root: well connected, nothing broken
    assert _broken_cuts(np.array([1.0, 1.0, 0.0]), np.array([1.0, 0.0, 1.0]), np.zeros(3), y,
                        edges, 3) == []
    # the same path with its root edges at a quarter: x(delta(S)) = 0.5 < 2
    cuts = _broken_cuts(np.array([1.0, 1.0, 0.0]), np.array([0.25, 0.0, 0.25]), np.zeros(3),
                        y, edges, 3)
    assert cuts and set(cuts[0][0]) >= {0, 1, 2} - set() and cuts[0][1] in cuts[0][0]


def test_bound_command_runs_the_tour_lp_beyond_the_labelling(tmp_path, capsys, monkeypatch):
    """`earlybird bound` runs the tour LP instead of the route bound where
    the latter cannot label (more than LABELLING_LIMIT targets: lowered
    here), and check holds a plan's tour_lp_bound to its W."""
    import json

    import earlybird.bounds.route
    from earlybird.cli import main

    monkeypatch.setattr(earlybird.bounds.route, "LABELLING_LIMIT", 4)
    s = random_scenario(3, targets=10, drones=2, rounds=2)
    plan = solve(s, "ils", seed=1)
    scn, p = written_case(tmp_path, s, plan)
    assert main(["bound", str(scn), str(p), "--json", "--time-limit", "4"]) == 0
    out = json.loads(capsys.readouterr().out)
    # (the route bound would price by the knapsack alone there: not run)
    assert set(out["bounds"]) == {"all_tours_bound", "tour_lp_bound"}
    assert out["bounds"]["tour_lp_bound"] >= plan.objective - 1e-6
    assert out["tour_lp_bound_run"]["stopped"] in {"converged", "stalled", "time"}
    assert main(["bound", str(scn), str(p)]) == 0
    text = capsys.readouterr().out
    assert "tour LP" in text and "route bound: not run" in text
    # plan --bounds writes it; check refuses one below the plan's own W
    q = tmp_path / "q.json"
    assert main(["plan", str(scn), "--bounds", "-o", str(q)]) == 0
    data = json.loads(q.read_text())
    assert data["tour_lp_bound"] >= data["metrics"]["weighted_coverage"] - 1e-6
    data["tour_lp_bound"] = data["metrics"]["weighted_coverage"] - 1
    q.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["check", str(scn), str(q)]) != 0
    assert "tour_lp_bound" in capsys.readouterr().out
