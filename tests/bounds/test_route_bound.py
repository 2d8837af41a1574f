"""The route (column-generation) bound is valid: never below the exhaustive
optimum on tiny scenarios, nor below any plan a solver returns."""

from __future__ import annotations

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from earlybird.bounds.all_tours import all_tours_bound
from earlybird.bounds.route import route_bound
from earlybird.solvers import SOLVERS, solve
from tests.conftest import (
    exhaustive_optimum,
    make_scenario,
    random_scenario,
    written_case,
)


def _tiny(seed, rounds, weights="ac", values=False, heterogeneous=False, targets=6):
    return random_scenario(seed, targets=targets, drones=2, rounds=rounds, weights=weights,
                           values=values, heterogeneous=heterogeneous)


CASES = [dict(rounds=1), dict(rounds=2), dict(rounds=3, weights="tc"),
         dict(rounds=2, values=True), dict(rounds=2, heterogeneous=True),
         dict(rounds=3, values=True, heterogeneous=True, weights=(3.0, 2.0, 2.0))]


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(f"{k}{v}" for k, v in c.items()))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_never_below_theexhaustive_optimum(case, seed):
    s = _tiny(seed, **case)
    best = exhaustive_optimum(s)
    bound = route_bound(s)
    assert bound.value >= best - 1e-6
    assert bound.proven  # tiny: the ng pricing completes and the LP converges
    # and with almost no time, still a bound
    assert route_bound(s, time_limit=1e-9).value >= best - 1e-6
    # one-way labelling and no heuristic pricing: the same LP, so the same bound
    alone = route_bound(s, bidirectional=False, heuristic_seeds=0)
    assert alone.proven and alone.value == pytest.approx(bound.value, abs=1e-6)


def test_top_like_single_round_is_tighter_than_the_all_tours_bound():
    """One round, two vehicles, prizes: the LP over flights sees that the
    vehicles cannot reach everything, where the knapsack LP does not."""
    s = make_scenario([(10.0 * k, 40.0 + 5 * (k % 3)) for k in range(8)],
                      [(0.0, 0.0), (0.0, 0.0)], battery=[120.0, 120.0], rounds=1,
                      weights="tc", hover_s=0.0, values=[3, 1, 4, 1, 5, 9, 2, 6])
    best = exhaustive_optimum(s)
    bound = route_bound(s)
    assert bound.value >= best - 1e-6
    assert bound.value <= all_tours_bound(s).value + 1e-6


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 3), st.booleans())
def test_never_below_any_solver(seed, rounds, values):
    s = random_scenario(seed, targets=10, drones=2, rounds=rounds, values=values,
                        heterogeneous=True)
    bound = route_bound(s, time_limit=5.0).value
    for method in sorted(SOLVERS):
        assert bound >= solve(s, method, seed=1).objective - 1e-6


def test_bound_command_json_names_every_bound_and_the_gap(tmp_path, capsys):
    import json

    from earlybird.cli import main

    s = random_scenario(3, targets=8, drones=2, rounds=2, heterogeneous=True)
    plan = solve(s, "ils", seed=1)
    scn, p = written_case(tmp_path, s, plan)
    assert main(["bound", str(scn), str(p), "--json", "--time-limit", "10"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["bounds"]) == {"all_tours_bound", "route_bound"}
    assert out["bound"] == min(out["bounds"].values())
    assert out["tight"] in out["bounds"]
    assert out["gap"] == pytest.approx(max(0.0, (out["bound"] - plan.objective) / out["bound"]))
    assert out["bound"] >= plan.objective - 1e-6
    assert main(["bound", str(scn), str(p)]) == 0
    text = capsys.readouterr().out
    assert "LP over flights" in text and "best bound" in text


def test_bound_json_through_the_real_entry_point_is_one_object_on_stdout(tmp_path):
    """The master is solved by HiGHS, whose first instance in a process
    writes a banner to file descriptor 1 (capsys cannot see it): stdout must
    still be the JSON object alone."""
    import json
    import subprocess
    import sys

    from earlybird.io.formats import write_scenario

    s = random_scenario(4, targets=8, drones=2, rounds=2)
    scn = tmp_path / "s.json"
    write_scenario(s, scn)
    proc = subprocess.run([sys.executable, "-m", "earlybird.cli", "bound", str(scn), "--json",
                           "--time-limit", "5"], capture_output=True, text=True, check=True)
    out = json.loads(proc.stdout)
    assert out["bound"] >= solve(s, "ils", seed=1).objective - 1e-6
    assert "HiGHS" not in proc.stdout


@pytest.mark.parametrize("seed", [0, 1])
def test_the_simplex_and_the_interior_point_master_bound_alike(seed):
    """Vertex duals (simplex) or central ones (interior point without
    crossover, dual feasible only to a tolerance, which the Lagrangian bound
    pays for): both bounds hold the optimum and converge to the same LP."""
    s = _tiny(seed, rounds=2, values=True, targets=8)
    best = exhaustive_optimum(s)
    central = route_bound(s, central_duals=True, time_limit=None)
    vertex = route_bound(s, central_duals=False, time_limit=None)
    assert central.proven and vertex.proven
    assert min(central.value, vertex.value) >= best - 1e-6
    assert central.lp_value == pytest.approx(vertex.lp_value, rel=1e-6)


def test_plan_bounds_writes_the_route_bound_and_check_holds_it_to_w(tmp_path, capsys):
    import json

    from earlybird.cli import main
    from earlybird.io.formats import write_scenario

    s = random_scenario(5, targets=8, drones=2, rounds=2)
    scn, p = tmp_path / "s.json", tmp_path / "p.json"
    write_scenario(s, scn)
    assert main(["plan", str(scn), "--bounds", "-o", str(p)]) == 0
    assert "bound over flights (LP)" in capsys.readouterr().out
    data = json.loads(p.read_text())
    assert data["route_bound"] >= data["metrics"]["weighted_coverage"] - 1e-6
    data["route_bound"] = data["metrics"]["weighted_coverage"] - 1
    p.write_text(json.dumps(data))
    assert main(["check", str(scn), str(p)]) != 0
    assert "route_bound" in capsys.readouterr().out


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("max_labels", [1, 5, 40])
@pytest.mark.parametrize("bidirectional", [False, True])
def test_a_labelling_cut_short_still_bounds_the_optimum(seed, max_labels, bidirectional):
    """With a label cap that stops every pricing early, the bound rests on the
    labels left (their completion bounds): still never below the optimum."""
    s = _tiny(seed, rounds=2, values=True, targets=8)
    best = exhaustive_optimum(s)
    bound = route_bound(s, max_labels=max_labels, heuristic_seeds=0, smoothing=0.0,
                        bidirectional=bidirectional)
    assert bound.value >= best - 1e-6


def _best_elementary(dist, prize, hover, battery):
    """The best prize of an elementary flight from the depot (node n) and
    back within ``battery`` (energy: metres + hover), by DP over subsets."""
    import numpy as np

    n = len(prize)
    inf = float("inf")
    energy = np.full((1 << n, n), inf)  # least energy to visit S, ending at j
    for j in range(n):
        energy[1 << j, j] = dist[n, j] + hover[j]
    best = 0.0
    for mask in range(1, 1 << n):
        for j in range(n):
            e = energy[mask, j]
            if e == inf:
                continue
            if e + dist[j, n] <= battery + 1e-9:
                best = max(best, sum(prize[k] for k in range(n) if mask >> k & 1))
            for k in range(n):
                if not mask >> k & 1:
                    nxt = mask | 1 << k
                    energy[nxt, k] = min(energy[nxt, k], e + dist[j, k] + hover[k])
    return best


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 1.0))
@example(560, 1.0)  # every prize <= 0: nothing to label
def test_completion_pruning_never_loses_the_best_elementary_flight(seed, spread):
    """The completion bound and an incumbent prune labels, never an
    elementary flight that beats the cut: the best prize returned is at least
    the best elementary flight's, found by DP (complete or cut short, with
    the frontier then)."""
    import numpy as np

    from earlybird.bounds._labelling import best_ng_route, ng_neighbourhoods

    rng = np.random.default_rng(seed)
    n = 8
    xy = rng.uniform(0, 100, (n + 1, 2))
    dist = np.ascontiguousarray(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)))
    prize = np.ascontiguousarray(rng.uniform(-spread, 1.0, n))
    hover = np.full(n, 2.0)
    battery = 250.0
    elementary = _best_elementary(dist, np.maximum(prize, 0.0), hover, battery)
    ng_nodes, ng_pos = ng_neighbourhoods(dist[:n, :n])
    others = np.sort(dist[:n, :n] + np.diag(np.full(n, np.inf)), axis=1)[:, :2]
    share = np.minimum(others, dist[:n, n:n + 1]).sum(axis=1) / 2  # <= half the 2 nearest
    completion = np.ascontiguousarray(hover + share)
    full = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6)
    pruned = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                           0.0, 0, completion, 0.0)
    assert pruned[2] and full[2]
    assert full[0] >= elementary - 1e-9  # ng-routes contain every elementary flight
    assert pruned[0] >= elementary - 1e-9
    assert pruned[0] <= full[0] + 1e-9
    for cap in (1, 3, 10):
        cut = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, cap,
                            0.0, 0, completion, 0.0)
        assert max(cut[0], cut[6]) >= elementary - 1e-9  # cut short: the frontier bounds it
    # bidirectional: labels to half the battery (or more), joined
    for half in (battery / 2, battery / 3, 0.6 * battery):
        both = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                             0.0, 5, completion, 0.0, half)
        assert both[2] and both[0] >= elementary - 1e-9
        for cap in (1, 3, 10, 30):
            cut = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, cap,
                                0.0, 5, completion, 0.0, half)
            assert max(cut[0], cut[6]) >= elementary - 1e-9
        # a join stopped early (after 0 or 1 pairs per label, complete
        # labelling or not) is cut short, its frontier over the labels above half
        for cap, work in ((10**6, 0), (10**6, 1), (30, 0)):
            cut = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, cap,
                                0.0, 5, completion, 0.0, half, False, np.inf, work)
            assert max(cut[0], cut[6]) >= elementary - 1e-9
            if cut[2]:  # no pair was needed: the same answer as the full join
                assert cut[0] == pytest.approx(both[0])
        # a deadline passed: stopped at the first label, still a bound (complete only
        # when no label was made, every prize <= 0 as hypothesis found with seed 560:
        # then exact)
        late = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                             0.0, 5, completion, 0.0, half, False, 0.0)
        assert max(late[0], late[6]) >= elementary - 1e-9
        assert not late[2] or late[0] == pytest.approx(both[0])
        # the user's Ctrl-C, with no deadline at all: the same, at once
        import earlybird.stopping

        earlybird.stopping._INTERRUPTED.set()
        try:
            stopped = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos,
                                    10**6, 0.0, 5, completion, 0.0, half)
        finally:
            earlybird.stopping._INTERRUPTED.clear()
        assert max(stopped[0], stopped[6]) >= elementary - 1e-9
        assert not stopped[2] or stopped[0] == pytest.approx(both[0])


def _flight(dist, route, hover, battery, prize):
    """A route as a flight: (elementary and within battery, its prize)."""
    n = len(prize)
    path = [n, *route, n]
    legs = sum(dist[a, b] for a, b in zip(path, path[1:], strict=False))
    energy = legs + sum(hover[j] for j in route)
    return len(set(route)) == len(route) and energy <= battery + 1e-6, sum(prize[j] for j in route)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_bidirectional_columns_are_flights_and_the_heuristic_finds_good_ones(seed):
    """The elementary routes a bidirectional labelling returns (the best and
    the extra columns) are flights of the class with the prize claimed, and
    so are the fast heuristic's (elementary, no ng-memory in dominance),
    whose best is never above the best elementary flight."""
    import numpy as np

    from earlybird.bounds._labelling import best_ng_route, ng_neighbourhoods

    rng = np.random.default_rng(seed)
    n = 9
    xy = rng.uniform(0, 100, (n + 1, 2))
    dist = np.ascontiguousarray(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)))
    prize = np.ascontiguousarray(rng.uniform(0.0, 1.0, n))
    hover = np.full(n, 2.0)
    battery = 300.0
    elementary = _best_elementary(dist, prize, hover, battery)
    ng_nodes, ng_pos = ng_neighbourhoods(dist[:n, :n], 4)
    for relaxed in (False, True):
        out = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                            0.0, 5, None, 0.0, battery / 2, relaxed)
        ok, got = _flight(dist, list(out[4]), hover, battery, prize)
        assert ok and got == pytest.approx(out[3])
        assert out[3] <= elementary + 1e-9
        for row in out[5]:
            ok, _ = _flight(dist, [int(j) for j in row if j >= 0], hover, battery, prize)
            assert ok
        if not relaxed:
            assert out[0] >= elementary - 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_never_below_the_optimum_with_zones_windows_and_releases(seed):
    """No-fly leg lengths, a drone that flies only some rounds and targets
    released late: the bound (bidirectional over the zones' legs, which are
    the same both ways) is still never below the exhaustive optimum."""
    from dataclasses import replace

    from tests.conftest import zoned_scenario

    s = zoned_scenario(seed, targets=8, drones=2, rounds=3)
    drones = (replace(s.drones[0], rounds_available=(2, 3)), *s.drones[1:])
    targets = tuple(replace(t, release_round=1 + k % 3) for k, t in enumerate(s.targets))
    s = replace(s, drones=drones, targets=targets)
    best = exhaustive_optimum(s)
    bound = route_bound(s)
    assert bound.proven and bound.value >= best - 1e-6
    assert route_bound(s, time_limit=1e-9).value >= best - 1e-6


def _open_flight(dist, route, hover, battery, prize):
    """An open route as a flight: depot (row n) -> route -> landing point (column n)."""
    n = len(prize)
    if not route:
        return True, 0.0
    legs = (dist[n, route[0]] + sum(dist[a, b] for a, b in zip(route, route[1:], strict=False))
            + dist[route[-1], n])
    energy = legs + sum(hover[j] for j in route)
    return len(set(route)) == len(route) and energy <= battery + 1e-6, sum(prize[j] for j in route)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_open_flights_are_labelled_from_both_ends(seed):
    """Flights from a depot to a landing point elsewhere: labels from the
    depot joined with labels from the landing point (``open_end``) give the
    best elementary flight found by DP, complete or cut short (with the
    frontier then), and every route they return is such a flight."""
    import numpy as np

    from earlybird.bounds._labelling import best_ng_route, ng_neighbourhoods

    rng = np.random.default_rng(seed)
    n = 8
    xy = rng.uniform(0, 100, (n, 2))
    depot, landing = rng.uniform(0, 100, 2), rng.uniform(0, 100, 2)
    dist = np.zeros((n + 1, n + 1))
    dist[:n, :n] = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    dist[n, :n] = np.hypot(*(xy - depot).T)  # from the depot
    dist[:n, n] = np.hypot(*(xy - landing).T)  # into the landing point
    prize = np.ascontiguousarray(rng.uniform(0.0, 1.0, n))
    hover = np.full(n, 2.0)
    battery = float(rng.uniform(150.0, 320.0))
    elementary = _best_elementary(dist, prize, hover, battery)
    ng_nodes, ng_pos = ng_neighbourhoods(dist[:n, :n], 4)
    others = np.sort(dist[:n, :n] + np.diag(np.full(n, np.inf)), axis=1)[:, :2]
    ends = np.minimum(dist[n, :n], dist[:n, n])[:, None]
    completion = np.ascontiguousarray(hover + np.minimum(others, ends).sum(axis=1) / 2)
    one_way = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                            0.0, 5, completion, 0.0, np.inf, False, np.inf, -1, True)
    assert one_way[2] and one_way[0] >= elementary - 1e-9
    for half in (battery / 2, battery / 3, 0.6 * battery):
        both = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                             0.0, 5, completion, 0.0, half, False, np.inf, -1, True)
        assert both[2] and both[0] >= elementary - 1e-9
        ok, got = _open_flight(dist, [int(j) for j in both[4]], hover, battery, prize)
        # (the best elementary one is a flight, not always the best: the join
        # stops at the first pair that fits, elementary or not)
        assert ok and got == pytest.approx(both[3]) and both[3] <= elementary + 1e-9
        for row in both[5]:
            assert _open_flight(dist, [int(j) for j in row if j >= 0], hover, battery, prize)[0]
        for cap in (1, 3, 10, 30):
            cut = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, cap,
                                0.0, 5, completion, 0.0, half, False, np.inf, -1, True)
            assert max(cut[0], cut[6]) >= elementary - 1e-9
        for cap, work in ((10**6, 0), (30, 0)):  # a join stopped early: the frontier
            cut = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, cap,
                                0.0, 5, completion, 0.0, half, False, np.inf, work, True)
            assert max(cut[0], cut[6]) >= elementary - 1e-9
        relaxed = best_ng_route(dist, n, prize, hover, 1.0, battery, ng_nodes, ng_pos, 10**6,
                                0.0, 5, None, 0.0, half, True, np.inf, -1, True)
        ok, got = _open_flight(dist, [int(j) for j in relaxed[4]], hover, battery, prize)
        assert ok and got == pytest.approx(relaxed[3]) and relaxed[3] <= elementary + 1e-9
