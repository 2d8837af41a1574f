"""Terrain (formats.md, "Optional keys: terrain"): the ground, the metres
climbed, the closed-flight identity the solvers plan with, and every
solver's plan against the checker's own sampling."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from earlybird.check import check_plan
from earlybird.errors import InputError
from earlybird.io.formats import scenario_from_dict, scenario_to_dict
from earlybird.model.energy import LinearEnergy, RotaryWingEnergy
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import flight_stats
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.terrain import Terrain
from earlybird.solvers import solve
from tests.conftest import exhaustive_optimum


def hills(side: float = 600.0, cell: float = 20.0, relief: float = 60.0, seed: int = 0,
          margin: float = 200.0) -> Terrain:
    """Gaussian hills and hollows over [-margin, side + margin]^2."""
    rng = np.random.default_rng(seed)
    n = int((side + 2 * margin) / cell) + 1
    x = -margin + np.arange(n) * cell
    xx, yy = np.meshgrid(x, x)
    h = np.full_like(xx, 300.0)
    for _ in range(5):
        cx, cy = rng.uniform(0, side, 2)
        r = rng.uniform(side / 12, side / 4)
        h += rng.uniform(-1, 1) * relief * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2)
                                                   / (2 * r * r))
    return Terrain(origin=(-margin, -margin), cell_m=cell, heights=h, agl_m=50.0)


def spec_climb(heights, origin, cell, agl, path):
    """The spec's metres climbed and descended, written out from formats.md
    with plain Python (no numpy, nothing of the project's)."""
    def ground(x, y):
        fx, fy = (x - origin[0]) / cell, (y - origin[1]) / cell
        rows, cols = len(heights), len(heights[0])
        assert 0 <= fx <= cols - 1 and 0 <= fy <= rows - 1
        j, i = min(int(math.floor(fx)), cols - 2), min(int(math.floor(fy)), rows - 2)
        tx, ty = fx - j, fy - i
        return ((heights[i][j] * (1 - tx) + heights[i][j + 1] * tx) * (1 - ty)
                + (heights[i + 1][j] * (1 - tx) + heights[i + 1][j + 1] * tx) * ty)

    up = down = 0.0
    for (px, py), (qx, qy) in zip(path[:-1], path[1:], strict=True):
        n = math.ceil(math.hypot(qx - px, qy - py) / (cell / 2))
        values = [ground(px + i / n * (qx - px), py + i / n * (qy - py)) + agl
                  for i in range(n + 1)] if n else []
        for a, b in zip(values[:-1], values[1:], strict=False):
            up += max(b - a, 0.0)
            down += max(a - b, 0.0)
    return up, down


def _hilly(seed: int = 0, targets: int = 40, *, wind: bool = False, zones: int = 0,
           energy=None, **kw) -> Scenario:
    over = {"wind": (4.0, 30.0 + 40 * seed), "wind_error_mps": 1.0} if wind else {}
    s = generate_scenario("fig1", seed=seed, targets=targets, drones=2, rounds=3,
                          no_fly=zones, **over, **kw)
    return replace(s, terrain=hills(seed=seed),
                   energy=energy or LinearEnergy(1.0, 1.0, climb_cost=3.0, descent_cost=0.5))


def test_the_ground_is_bilinear_in_the_samples_and_unknown_outside_or_next_to_null():
    h = np.array([[0.0, 10.0, 20.0], [30.0, 40.0, np.nan]])
    t = Terrain(origin=(100.0, 200.0), cell_m=10.0, heights=h, agl_m=30.0)
    assert t.ground([100.0, 200.0]) == 0.0
    assert t.ground([100.0, 210.0]) == 30.0  # a sample (on the top edge)
    assert t.ground([105.0, 205.0]) == pytest.approx((0 + 10 + 30 + 40) / 4)
    assert t.ground([102.0, 200.0]) == pytest.approx(2.0)
    assert np.isnan(t.ground([99.9, 205.0]))  # outside
    assert np.isnan(t.ground([115.0, 202.0]))  # a null sample around it
    assert t.extent == (100.0, 200.0, 120.0, 210.0)


def test_metres_climbed_follow_the_spec_sampling_and_reverse_into_descents():
    t = hills(seed=3)
    rng = np.random.default_rng(1)
    heights = [[float(v) for v in row] for row in t.heights]
    for _ in range(30):
        path = rng.uniform(-150, 750, size=(rng.integers(2, 5), 2))
        up, down = t.climb(path)
        ref_up, ref_down = spec_climb(heights, t.origin, t.cell_m, t.agl_m, path.tolist())
        assert up == pytest.approx(ref_up, rel=1e-9, abs=1e-9)
        assert down == pytest.approx(ref_down, rel=1e-9, abs=1e-9)
        back_up, back_down = t.climb(path[::-1])
        assert back_up == pytest.approx(down, rel=1e-9, abs=1e-9)
        assert back_down == pytest.approx(up, rel=1e-9, abs=1e-9)
    # a plane ramp climbs its rise exactly, whatever the sampling
    x = np.arange(11) * 30.0
    ramp = Terrain((0.0, 0.0), 30.0, np.tile(0.1 * x, (11, 1)), 60.0)
    assert ramp.climb(np.array([[0.0, 10.0], [300.0, 250.0]])) == pytest.approx((30.0, 0.0))
    # a ridge one sample wide: the samples every cell / 2 fall on its crest
    ridge = np.zeros((3, 5))
    ridge[:, 2] = 50.0
    crest = Terrain((0.0, 0.0), 10.0, ridge, 10.0)
    assert crest.climb(np.array([[5.0, 10.0], [35.0, 10.0]])) == pytest.approx((50.0, 50.0))
    # and between two samples it is cut: 6 intervals of 4.5 m, none on the crest
    assert crest.climb(np.array([[6.0, 10.0], [33.0, 10.0]])) == pytest.approx((47.5, 47.5))


def test_the_solvers_variation_matrix_agrees_with_the_checkers_own_sampling():
    from earlybird.engines.terrain import variation_matrix

    t = hills(seed=2)
    points = np.random.default_rng(0).uniform(-100, 700, size=(60, 2))
    v = variation_matrix(t, points)
    assert np.allclose(v, v.T)
    for a, b in [(0, 1), (5, 40), (59, 3), (12, 12)]:
        up, down = t.climb(points[[a, b]])
        assert v[a, b] == pytest.approx(up + down, rel=1e-9, abs=1e-9)
    far = np.vstack([points[:2], [[5000.0, 0.0]]])  # off the grid: no ground
    assert np.isinf(variation_matrix(t, far)[0, 2])


@pytest.mark.parametrize("case", ["calm", "wind", "zones", "wind-zones"])
def test_a_closed_flight_costs_in_the_planning_view_what_it_costs_over_terrain(case):
    from earlybird.solvers._view import planning_view

    s = _hilly(1, targets=30, wind="wind" in case, zones=3 if "zones" in case else 0)
    view = planning_view(s)
    assert view.terrain is None
    rng = np.random.default_rng(4)
    reachable = np.flatnonzero(s.reachable.any(axis=0))
    for _ in range(25):
        flight = rng.choice(reachable, size=rng.integers(1, 7), replace=False)
        u, k = int(rng.integers(2)), int(rng.integers(3))
        exact = flight_stats(s, u, flight, round_index=k)
        planned = flight_stats(view, u, flight, round_index=k)
        # the view's battery lacks the take-off and landing: compare the rest
        lift = s.drones[u].battery - view.drones[u].battery
        assert planned.worst_energy + lift == pytest.approx(exact.worst_energy, rel=1e-9)
        assert exact.distance_m == pytest.approx(
            flight_stats(replace(s, terrain=None), u, flight).distance_m)


def test_take_off_landing_and_climbs_are_charged_as_the_spec_says():
    t = Terrain((-100.0, -100.0), 50.0, np.array([[100.0, 100.0, 100.0, 100.0],
                                                 [100.0, 100.0, 100.0, 100.0],
                                                 [100.0, 100.0, 100.0, 180.0],
                                                 [100.0, 100.0, 100.0, 100.0]]), 40.0)
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 10_000.0, 10.0),),
                 targets=(Target("t", (0.0, 50.0), hover_s=0.0),
                          Target("hill", (50.0, 0.0), hover_s=0.0)),
                 rounds=1, terrain=t, energy=LinearEnergy(1.0, 2.0, 3.0, 0.5))
    up, down = t.climb(np.array([[0.0, 0.0], [0.0, 50.0], [50.0, 0.0], [0.0, 0.0]]))
    assert up == pytest.approx(down) and up > 0  # a closed flight
    stats = flight_stats(s, 0, [0, 1])
    metres = 50 + math.hypot(50, 50) + 50
    assert stats.distance_m == pytest.approx(metres)  # horizontal
    assert stats.duration_s == pytest.approx(metres / 10.0)
    assert stats.energy == pytest.approx(2.0 * metres + 3.0 * (40 + up) + 0.5 * (40 + down))


def test_a_depot_off_the_ground_is_refused_and_a_target_off_it_is_unreachable():
    h = np.full((5, 5), 50.0)
    h[4, 4] = np.nan
    t = Terrain((0.0, 0.0), 100.0, h, 30.0)
    targets = (Target("a", (100.0, 100.0)), Target("corner", (390.0, 390.0)),
               Target("out", (100.0, 900.0)))
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 5000.0, 10.0),), targets=targets, rounds=2,
                 terrain=t, energy=LinearEnergy(climb_cost=1.0))
    assert s.reachable.tolist() == [[True, False, False]]
    result = solve(s, "gap")
    assert result.plan.extras["unreachable"] == ["corner", "out"]
    assert check_plan(s, result.plan).ok
    with pytest.raises(ValueError, match=r"drone 'v': depot \[450.0, 0.0\] has no ground "
                                         r"height \(the terrain covers x 0..400, y 0..400"):
        Scenario(drones=(Drone("v", (450.0, 0.0), 5000.0, 10.0),), targets=targets,
                 rounds=1, terrain=t)


def test_the_scenario_file_carries_terrain_and_climb_costs_and_refuses_bad_ones():
    s = _hilly(0, targets=5)
    data = json.loads(json.dumps(scenario_to_dict(s)))
    data["terrain"]["heights"][0][0] = None
    back = scenario_from_dict(data, "s.json")
    assert np.isnan(back.terrain.heights[0, 0])
    assert np.array_equal(back.terrain.heights[1:], s.terrain.heights[1:])
    assert back.energy == s.energy
    assert scenario_to_dict(back) == data
    flat = scenario_to_dict(generate_scenario("fig1", targets=3))
    assert "climb_cost" not in flat["energy"] and "terrain" not in flat
    cases = [
        (lambda d: d["terrain"].update(cell_m=0), "s.json: terrain.cell_m: must be a number > 0"),
        (lambda d: d["terrain"]["heights"][1].pop(), "s.json: terrain.heights[1]: "),
        (lambda d: d["terrain"]["heights"][2].__setitem__(3, "high"),
         "s.json: terrain.heights[2][3]: expected a number or null, got 'high'"),
        (lambda d: d["terrain"].update(agl_m=-5), "terrain.agl_m: must be a number >= 0"),
        (lambda d: d["terrain"].pop("agl_m"), "s.json: terrain.agl_m: required"),
        (lambda d: d["terrain"].update(origin=[0, "x"]), "terrain.origin: expected [x, y]"),
        (lambda d: d["terrain"].update(heights=[[1.0, 2.0]]), "at least 2 x 2"),
        (lambda d: d["terrain"].update(origin=[5000.0, 5000.0]),
         "has no ground height (the terrain covers"),
    ]
    for change, message in cases:
        bad = json.loads(json.dumps(data))
        change(bad)
        with pytest.raises(InputError, match=message.replace("[", r"\[").replace("(", r"\(")):
            scenario_from_dict(bad, "s.json")


def test_the_rotary_wing_model_pays_the_potential_energy_of_its_climbs():
    energy = RotaryWingEnergy()
    drone = Drone("u", (0.0, 0.0), 80.0, 10.0)
    c, d = energy.climb_costs(drone)
    joules = energy.mass_kg * 9.80665 * 100.0 / energy.efficiency  # 100 m climbed
    assert 100.0 * c == pytest.approx(joules / 3600 / (1 - energy.reserve))
    assert d == 0.0


@pytest.mark.parametrize("method", ["ils", "gap", "opt", "tctpa"])
@pytest.mark.parametrize("case", ["calm", "wind-zones"])
def test_every_solver_plans_what_the_checker_accepts_over_terrain(method, case):
    s = _hilly(2, targets=14, wind="wind" in case, zones=2 if "zones" in case else 0,
               battery=1500.0)
    extra = {"iterations": 2000} if method == "ils" else {}
    result = solve(s, method, seed=0, time_limit=20, **extra)
    report = check_plan(s, result.plan)
    assert report.ok, report.problems
    assert result.objective > 0
    assert result.plan.metrics.energy_total == pytest.approx(report.metrics.energy_total)


def test_the_terrain_blind_plan_fails_where_the_terrain_plan_passes():
    s = _hilly(3, targets=40, battery=1800.0)
    blind = solve(replace(s, terrain=None), "gap")
    assert not check_plan(s, blind.plan).ok  # it flies the climbs it did not pay for
    assert check_plan(s, solve(s, "gap").plan).ok


@pytest.mark.parametrize("seed", [0, 1])
def test_bounds_stay_above_the_exhaustive_optimum_over_terrain(seed):
    from earlybird.bounds.all_tours import all_tours_bound
    from earlybird.bounds.route import route_bound
    from earlybird.bounds.tour_lp import tour_lp_bound

    s = generate_scenario("fig1", seed=seed, targets=6, drones=2, rounds=2, battery=1500.0,
                          side_m=400.0)
    s = replace(s, terrain=hills(side=400.0, relief=80.0, seed=seed),
                energy=LinearEnergy(1.0, 1.0, climb_cost=4.0, descent_cost=1.0))
    optimum = exhaustive_optimum(s)
    assert optimum > 0
    tol = 1e-6 * max(1.0, optimum)
    assert all_tours_bound(s).value >= optimum - tol
    assert route_bound(s, time_limit=30).value >= optimum - tol
    assert tour_lp_bound(s, time_limit=30).value >= optimum - tol
    # and the planner reaches it on instances this small
    assert solve(s, "opt").objective <= optimum + tol


def test_a_replan_over_terrain_keeps_the_flown_rounds_and_passes_the_checker():
    s = _hilly(4, targets=30)
    first = solve(s, "gap")
    history = [tuple(r[:1]) for r in first.plan.tours]
    again = solve(s, "ils", history=history, fixed_rounds=1, iterations=500, time_limit=20)
    assert [tuple(r[:1]) for r in again.plan.tours] == history
    assert check_plan(s, again.plan).ok


def test_a_mission_flown_without_faults_over_terrain_comes_back_as_planned():
    from earlybird.operations.simulate import Faults, simulate_mission

    s = _hilly(5, targets=30, battery=1600.0)
    plan = solve(s, "gap")
    outcome = simulate_mission(s, Faults(), "static", method="gap")
    assert outcome.crashes == 0 and outcome.aborted == 0
    assert outcome.weighted_coverage == pytest.approx(plan.objective)
    # the simulator's own leg-by-leg energy is the flight's exact energy
    from earlybird.operations.simulate import _Flight

    for u, k, flight in plan.plan.flights():
        fly = _Flight(s, u, k, 1.0, 1.0, np.zeros(2), np.random.default_rng(0), 0.0)
        stops = [s.depot_node(u), *flight, s.depot_node(u)]
        used = fly.lift[0] + fly.lift[1] + sum(
            fly.true(p, q, float(s.hover_s[q]) if q < s.num_targets else 0.0)
            for p, q in zip(stops[:-1], stops[1:], strict=True))
        assert used == pytest.approx(flight_stats(s, u, flight, round_index=k).energy)


def test_a_path_over_unknown_ground_is_named_by_the_checker_and_avoided_by_solvers():
    h = np.full((6, 6), 50.0)
    h[2, 3] = np.nan  # a hole in the DEM between the depot and target a
    t = Terrain((0.0, 0.0), 100.0, h, 30.0)
    s = Scenario(drones=(Drone("u", (50.0, 50.0), 50_000.0, 10.0),),
                 targets=(Target("a", (450.0, 250.0)), Target("b", (50.0, 450.0))), rounds=1,
                 terrain=t, energy=LinearEnergy(climb_cost=1.0))
    from earlybird.check import Kind
    from earlybird.model.plan import Plan

    report = check_plan(s, Plan.from_tours(s, [[[0, 1]]], "by hand"))
    assert report.kinds() == {Kind.AIRSPACE}
    assert "passes where the terrain has no ground height" in report.problems[0].message
    for method in ("gap", "ils", "tctpa", "opt"):
        result = solve(s, method, **({"iterations": 100} if method == "ils" else {}))
        assert [list(f) for f in result.plan.tours[0] if len(f)] == [[1]], method
        assert check_plan(s, result.plan).ok


def test_generated_relief_is_seeded_scaled_and_leaves_the_targets_where_they_were(tmp_path):
    flat = generate_scenario("paper", seed=4, targets=50)
    hilly = generate_scenario("paper", seed=4, targets=50, relief_m=150.0, climb_cost=2.0)
    assert hilly.terrain is not None and flat.terrain is None
    assert hilly.terrain.relief_m == pytest.approx(150.0, abs=0.02)
    assert np.array_equal(hilly.target_xy, flat.target_xy)
    assert hilly.energy.climb_cost == 2.0
    again = generate_scenario("paper", seed=4, targets=50, relief_m=150.0, climb_cost=2.0)
    assert np.array_equal(again.terrain.heights, hilly.terrain.heights)
    other = generate_scenario("paper", seed=5, targets=50, relief_m=150.0)
    assert not np.array_equal(other.terrain.heights, hilly.terrain.heights)
    assert np.isfinite(hilly.terrain.ground(np.vstack([hilly.target_xy, hilly.depot_xy]))).all()
    from earlybird.cli import main

    assert main(["generate", "--preset", "fig1", "--relief", "80", "--climb-cost", "3",
                 "-o", str(tmp_path / "g.json")]) == 0
    data = json.loads((tmp_path / "g.json").read_text())
    assert data["energy"]["climb_cost"] == 3.0 and data["terrain"]["agl_m"] == 60.0
    with pytest.raises(ValueError, match="relief_m: must be in"):
        generate_scenario("fig1", relief_m=-1.0)
