"""Wind on large maps (issue 34): leg energies computed when asked instead of
(S, S) matrices, the kernels' closed form and their member-wise battery test,
the granular insertion positions, and the lanes' start.

The maps here are small; ``DENSE_WIND_BYTES`` set to 0 makes them take the
large maps' path, and the dense path is the oracle.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from earlybird.check import check_plan
from earlybird.errors import InputError
from earlybird.model import wind_costs
from earlybird.model.energy import RotaryWingEnergy
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import compute_metrics, flight_stats
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.wind import RoundWind, Wind, WindVector
from earlybird.solvers import _ils_kernels as K
from earlybird.solvers import solve
from earlybird.tours.sweep import sweep_tours


def _spread_wind(speed=6.0, from_deg=250.0, error=2.0) -> Wind:
    return Wind(RoundWind(WindVector(speed, from_deg))).spread(error)


def _windy(seed=3, targets=40, energy=None, limit=16.0) -> Scenario:
    s = generate_scenario("fig1", seed=seed, targets=targets, drones=3, rounds=3,
                          battery=2500.0, side_m=600.0)
    s = replace(s, wind=_spread_wind(), drones=tuple(
        replace(d, max_airspeed_mps=limit) for d in s.drones))
    return replace(s, energy=energy) if energy is not None else s


@pytest.fixture
def large(monkeypatch):
    """Every windy map takes the large maps' path."""
    monkeypatch.setattr(wind_costs, "DENSE_WIND_BYTES", 0)


def _fresh(s: Scenario) -> Scenario:
    return replace(s)  # a new object: its wind costs are made anew


@pytest.mark.parametrize("energy", [None, RotaryWingEnergy()])
def test_energies_computed_when_asked_are_the_matrices(energy, monkeypatch):
    dense = _windy(energy=energy).wind_costs
    assert dense.dense
    monkeypatch.setattr(wind_costs, "DENSE_WIND_BYTES", 0)
    s = _windy(energy=energy)
    costs = s.wind_costs
    assert not costs.dense
    rng = np.random.default_rng(0)
    a = rng.integers(0, s.legs.num_nodes, (7, 5))
    b = rng.integers(0, s.legs.num_nodes, (7, 5))
    for key in range(costs.num_keys):
        full = dense.member_matrices(key)
        np.testing.assert_allclose(costs.member_energy(key, a, b), full[:, a, b], rtol=1e-12)
        np.testing.assert_allclose(costs.member_energy(key, a, b, 0), full[0][a, b], rtol=1e-12)
        np.testing.assert_allclose(costs.worst_energy(key, a, b), dense.matrix(key)[a, b],
                                   rtol=1e-12)
    np.testing.assert_allclose(costs.drone_worst_energy(1, a, b), dense.drone_matrix(1)[a, b],
                               rtol=1e-12)
    assert not costs._member_matrices  # nothing of size S x S was built


@pytest.mark.parametrize("energy", [None, RotaryWingEnergy()])
def test_the_kernels_closed_form_is_the_worst_members_energy(energy):
    s = _windy(energy=energy)
    costs = s.wind_costs
    per_metre = 0.7
    params = costs.kernel_params(0, per_metre, 12)  # padded beyond the class's 9 members
    xy = s.legs.points
    rng = np.random.default_rng(1)
    for _ in range(200):
        a, b = rng.integers(0, len(xy), 2)
        want = float(costs.matrix(0)[a, b]) / per_metre
        got = K.routes.wind_leg(xy[b, 0] - xy[a, 0], xy[b, 1] - xy[a, 1], params)
        # linear interpolation of the rate: exact for the linear model
        assert got == pytest.approx(want, rel=1e-9 if energy is None else 1e-5)


def test_a_leg_above_the_airspeed_limit_is_infinite_in_the_kernels():
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 1e6, 8.0, max_airspeed_mps=12.0),),
                 targets=(Target("east", (1000.0, 0.0)),), rounds=1,
                 wind=Wind(RoundWind(WindVector(5.0, 90.0))))  # from the east
    params = s.wind_costs.kernel_params(0, 1.0, 1)
    assert K.routes.wind_leg(1000.0, 0.0, params) == np.inf  # 13 m/s into the wind
    assert K.routes.wind_leg(-1000.0, 0.0, params) == pytest.approx(1000.0 * 3 / 8)


def test_member_metres_are_the_exact_tests_and_at_most_the_legs_worst_sum():
    s = _windy()
    costs = s.wind_costs
    params = costs.kernel_params(0, 1.0, 9)  # linear model, distance_cost 1
    xy = s.legs.points
    rng = np.random.default_rng(2)
    n = s.num_targets
    for _ in range(20):
        route = rng.permutation(n)[: rng.integers(1, 12)]
        nodes = np.zeros((1, n + 1), dtype=np.int64)
        nodes[0, : len(route)] = route
        length = np.array([len(route)])
        exact = K.routes.member_metres(nodes, length, 0, xy[:, 0], xy[:, 1], params, (n, n))
        legs = flight_stats(s, 0, list(route))
        hover = s.energy.hover_cost * float(s.hover_s[route].sum())
        assert exact + hover == pytest.approx(legs.worst_energy, rel=1e-9)
        stops = [n, *route, n]
        worst_sum = costs.worst_energy(0, stops[:-1], stops[1:]).sum()
        assert exact <= worst_sum + 1e-9


def test_granular_positions_with_every_target_marked_are_the_full_scan():
    s = _windy(limit=30.0)  # (random routes: no leg above the airspeed limit)
    params = s.wind_costs.kernel_params(0, 1.0, 9)
    xy, n = s.legs.points, s.num_targets
    rng = np.random.default_rng(3)
    for _ in range(20):
        route = rng.permutation(n)[:15]
        i = int(rng.permutation(np.setdiff1d(np.arange(n), route))[0])
        nodes = np.zeros((1, n + 1), dtype=np.int64)
        nodes[0, :15] = route
        length = np.array([15])
        edge = np.zeros((1, n + 2))
        K.route_edges(nodes, length, edge, 0, xy[:, 0], xy[:, 1], params, (n, n))
        full = K.best_position(nodes, length, edge, 0, i, xy[:, 0], xy[:, 1], params, (n, n))
        marked = K.routes.best_position_near(nodes, length, edge, 0, i, xy[:, 0], xy[:, 1],
                                             params, (n, n), np.full(n, 7), 7)
        assert marked == pytest.approx(full)
        none = K.routes.best_position_near(nodes, length, edge, 0, i, xy[:, 0], xy[:, 1],
                                           params, (n, n), np.zeros(n, dtype=np.int64), 7)
        def leg(a, b):
            return K.routes.wind_leg(xy[b, 0] - xy[a, 0], xy[b, 1] - xy[a, 1], params)

        ends = {0: leg(n, i) + leg(i, route[0]) - edge[0, 0],
                15: leg(route[-1], i) + leg(i, n) - edge[0, 15]}
        best = min(ends, key=ends.get)  # next to the depot only
        assert none == pytest.approx((ends[best], best))


def test_a_polish_never_raises_the_worst_members_metres():
    # 2-opt shortens the sum of the legs' worst members; the battery test is
    # each member's own sum, which such a move may raise: it is then undone
    s = _windy(targets=30, limit=30.0)
    params = s.wind_costs.kernel_params(0, 1.0, 9)
    xy, n = s.legs.points, s.num_targets
    rng = np.random.default_rng(4)
    for _ in range(30):
        route = rng.permutation(n)[:20]
        nodes = np.zeros((1, n + 1), dtype=np.int64)
        nodes[0, :20] = route
        length = np.array([20])
        edge = np.zeros((1, n + 2))
        rdist = np.array([K.route_edges(nodes, length, edge, 0, xy[:, 0], xy[:, 1], params,
                                        (n, n))])
        before = rdist[0]
        K.two_opt(nodes, length, rdist, edge, 0, xy[:, 0], xy[:, 1], params, (n, n), 1e-9)
        assert sorted(nodes[0, :20]) == sorted(route)
        after = K.routes.member_metres(nodes, length, 0, xy[:, 0], xy[:, 1], params, (n, n))
        assert rdist[0] == pytest.approx(after) and after <= before + 1e-9
        K.or_opt(nodes, length, rdist, edge, 0, xy[:, 0], xy[:, 1], params, (n, n), 1e-9)
        assert K.routes.member_metres(nodes, length, 0, xy[:, 0], xy[:, 1], params, (n, n)) <= (
            after + 1e-9)


@pytest.mark.parametrize("energy", [None, RotaryWingEnergy()])
def test_ils_on_the_large_maps_path_plans_what_the_checker_accepts(large, energy):
    if energy is not None:  # batteries in Wh for the rotary-wing model
        s = _windy(energy=energy)
        s = replace(s, drones=tuple(replace(d, battery=25.0) for d in s.drones))
    else:
        s = _windy()
    assert not s.wind_costs.dense
    result = solve(s, "ils", seed=0, iterations=1500)
    report = check_plan(s, result.plan)
    assert report.ok, report.problems
    assert result.objective > 0
    again = solve(_fresh(s), "ils", seed=0, iterations=1500)
    assert again.plan.tours == result.plan.tours  # same seed, same plan


def test_the_exact_test_fits_more_than_the_legs_worst_members(monkeypatch):
    # lanes along the wind: per leg the worst member is a headwind one way and
    # a weak tailwind the other, each member's own sum is far lower; the dense
    # path plans with the legs' worst members, the large maps' path with each
    # member's sum, so its flights hold more of the targets
    targets = tuple(Target(f"t{k}", (100.0 + 40.0 * (k % 25), 30.0 * (k // 25)))
                    for k in range(100))
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 4000.0, 8.0, max_airspeed_mps=17.0),),
                 targets=targets, rounds=1, wind=_spread_wind(6.0, 270.0, 2.0))
    # (wind_fill off: the search's own battery test is what is compared)
    dense = solve(s, "ils", seed=0, iterations=2000, wind_fill=False)
    monkeypatch.setattr(wind_costs, "DENSE_WIND_BYTES", 0)
    s = _fresh(s)
    exact = solve(s, "ils", seed=0, iterations=2000, wind_fill=False)
    assert check_plan(s, exact.plan).ok
    assert exact.objective > 1.05 * dense.objective


def test_a_method_that_needs_every_leg_refuses_a_map_too_large_in_one_line(monkeypatch):
    monkeypatch.setattr(wind_costs, "DENSE_WIND_BYTES", 0)
    monkeypatch.setattr(wind_costs, "MAX_WIND_MATRIX_BYTES", 1000)
    s = _windy()
    with pytest.raises(InputError) as err:
        s.wind_costs.member_matrices(0)
    text = str(err.value)
    assert "\n" not in text and "ils or gap" in text and "GiB" in text


def test_sweep_tours_fly_lanes_outwards_within_every_members_battery():
    # a lattice north of one depot: the first round takes the rows nearest it
    rows = [(x * 35.0 + (17.5 if y % 2 else 0.0), 30.0 * y + 20.0)
            for y in range(20) for x in range(20)]
    s = Scenario(drones=(Drone("u", (350.0, 0.0), 6000.0, 8.0, max_airspeed_mps=17.0),),
                 targets=tuple(Target(f"t{k}", xy) for k, xy in enumerate(rows)), rounds=4,
                 wind=_spread_wind(5.0, 200.0, 2.0))
    tours = sweep_tours(s)
    flown = [i for r in tours[0] for i in r]
    assert len(flown) == len(set(flown)) > 0
    assert check_plan(s, compute_plan(s, tours)).ok
    y = s.target_xy[:, 1]
    first, later = tours[0][0], [i for r in tours[0][1:] for i in r]
    assert later and y[first].max() <= y[later].min() + 30.0  # lane by lane outwards
    for k, flight in enumerate(tours[0]):  # each flight is full: the next target won't fit
        rest = [i for r in tours[0][k + 1:] for i in r]
        if flight and rest:
            stats = flight_stats(s, 0, [*flight, rest[0]], round_index=k)
            assert stats.worst_energy > s.drones[0].battery


def compute_plan(s: Scenario, tours):
    from earlybird.model.plan import Status
    from earlybird.solvers._result import solver_result

    return solver_result(s, tours, solver="sweep", status=Status.FEASIBLE, runtime_s={}).plan


def test_sweep_tours_pass_over_a_target_no_member_lets_them_return_from():
    # straight into the wind at the drone's airspeed limit: that leg cannot be flown
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 1e5, 8.0, max_airspeed_mps=13.0),),
                 targets=(Target("downwind", (500.0, 0.0)), Target("north", (0.0, 500.0))),
                 rounds=1, wind=Wind(RoundWind(WindVector(6.0, 270.0))))  # from the west
    assert np.isinf(flight_stats(s, 0, [0]).worst_energy)
    flights = sweep_tours(s)[0]
    assert [s.targets[i].id for f in flights for i in f] == ["north"]
    assert compute_metrics(s, [flights]).weighted_coverage > 0


def test_the_linear_models_relaxation_is_the_calm_map_with_the_same_legs():
    from earlybird.bounds.relaxation import calm_relaxation

    s = _windy()
    relaxed = calm_relaxation(s)
    assert relaxed.wind is None and not relaxed.windy
    assert relaxed.legs is s.legs  # nothing of size S x S
    assert all(d.max_airspeed_mps is None for d in relaxed.drones)
    # the proof's inequality, flight by flight: air metres >= ground metres
    rng = np.random.default_rng(5)
    for _ in range(30):
        flight = list(rng.permutation(s.num_targets)[: rng.integers(1, 8)])
        for k in range(s.rounds):
            windy = s.wind_costs.flight_energy(0, k, flight)
            calm = flight_stats(relaxed, 0, flight).energy
            assert np.all(windy[np.isfinite(windy)] >= calm - 1e-9)


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("energy", [None, RotaryWingEnergy()])
def test_bounds_on_the_large_maps_relaxations_stay_above_the_windy_optimum(
        seed, energy, monkeypatch):
    from earlybird.bounds import relaxation
    from earlybird.bounds.all_tours import all_tours_bound
    from earlybird.bounds.route import route_bound
    from tests.conftest import exhaustive_optimum

    monkeypatch.setattr(relaxation, "MAX_CLOSURE_STOPS", 0)  # the rotary model: shrunk
    s = generate_scenario("fig1", seed=seed, targets=6, drones=2, rounds=2, battery=1500.0,
                          side_m=400.0)
    s = replace(s, wind=_spread_wind(4.0, seed * 70.0, 1.5))
    if energy is not None:
        s = replace(s, energy=energy, drones=tuple(replace(d, battery=2.0) for d in s.drones))
    optimum = exhaustive_optimum(s)
    assert optimum > 0
    tol = 1e-6 * max(1.0, optimum)
    assert all_tours_bound(s).value >= optimum - tol
    assert route_bound(s, time_limit=30).value >= optimum - tol


@pytest.mark.parametrize("windy", [False, True])
def test_a_large_maps_default_start_is_never_below_the_lanes(windy, monkeypatch):
    from earlybird.solvers import ils
    from earlybird.solvers.gap import solve_gap

    monkeypatch.setattr(ils, "LARGE_MAP", 10)  # this map counts as large
    calls = []
    real = ils.sweep_tours
    monkeypatch.setattr(ils, "sweep_tours", lambda s: calls.append(1) or real(s))
    s = _windy(targets=60) if windy else replace(_windy(targets=60), wind=None)
    result = solve(s, "ils", seed=0, iterations=300)
    assert calls  # the lanes' start was built beside GaP's
    assert check_plan(s, result.plan).ok
    lanes = compute_metrics(s, sweep_tours(s)).weighted_coverage
    assert result.objective >= max(lanes, solve_gap(s).objective) - 1e-9


def test_the_fills_sieve_on_a_large_map_is_exact_near_the_flight():
    from earlybird.solvers._wind_fill import NEAREST, _NearFlight

    rng = np.random.default_rng(6)
    points = rng.uniform(0, 1000, (500, 2))
    stops = rng.uniform(0, 1000, (5, 2))
    exact = _NearFlight(points, dense=True).flight(stops)
    sieve = _NearFlight(points, dense=False)
    assert sieve.tree is not None
    near = sieve.flight(stops)
    assert np.all(near >= exact - 1e-9)  # never nearer than it is
    closest = np.argsort(exact)[:NEAREST]  # the flight's nearest targets are all exact
    np.testing.assert_allclose(near[closest], exact[closest])
    extra = rng.uniform(0, 1000, 2)
    sieve.add(near, extra)
    mine = ((points - extra) ** 2).sum(axis=1)
    assert np.all(near >= np.minimum(exact, mine) - 1e-9)
    assert np.all(near[np.argsort(mine)[:NEAREST]] <= mine[np.argsort(mine)[:NEAREST]] + 1e-9)
