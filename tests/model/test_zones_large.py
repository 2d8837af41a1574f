"""No-fly zones on large maps (issue 34): legs around zones kept per stop
(:class:`CornerLegs`: lengths to the corners, clear radii) instead of an
(S, S) matrix, the kernels' zone test and bent legs, and wind on them.

The maps here are small; ``MAX_AIRSPACE_STOPS`` (and in wind
``DENSE_WIND_BYTES``) set to 0 make them take the large maps' path, and the
matrix (:class:`AirspaceLegs`) is the oracle.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from earlybird.check import check_plan
from earlybird.errors import InputError
from earlybird.model import distances, wind_costs
from earlybird.model.airspace import Airspace, Zone
from earlybird.model.distances import AirspaceLegs, CornerLegs, PairLegs
from earlybird.model.generate import generate_scenario
from earlybird.model.wind import RoundWind, Wind, WindVector
from earlybird.model.wind_costs import WindCosts
from earlybird.solvers import _ils_kernels as K
from earlybird.solvers import solve
from earlybird.solvers.ils import calm_params

pytest.importorskip("shapely")


def _zones(rng: np.random.Generator, count: int = 5) -> Airspace:
    zones = []
    for z in range(count):
        c, r = rng.uniform(150, 850, 2), rng.uniform(30, 90)
        n, turn = int(rng.integers(3, 8)), rng.uniform(0, 6)
        zones.append(Zone(f"z{z}", tuple((c[0] + r * np.cos(turn + 2 * np.pi * j / n),
                                          c[1] + r * np.sin(turn + 2 * np.pi * j / n))
                                         for j in range(n))))
    boundary = ((-50.0, -50.0), (1050.0, -50.0), (1050.0, 600.0), (600.0, 600.0),
                (600.0, 1050.0), (-50.0, 1050.0))  # an L: concave corners bend legs too
    return Airspace(no_fly=tuple(zones), boundary=boundary)


@pytest.fixture(scope="module")
def mapped():
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 1000, (600, 2))
    airspace = _zones(rng)
    return points, airspace, AirspaceLegs(points, airspace), CornerLegs(points, airspace)


def test_corner_legs_are_the_matrix_leg_by_leg(mapped):
    points, _, matrix_legs, corner = mapped
    rng = np.random.default_rng(1)
    a, b = rng.integers(0, len(points), 20_000), rng.integers(0, len(points), 20_000)
    truth, got = matrix_legs.matrix[a, b], corner.between(a, b)
    same = a == b  # (the matrix puts 0 on a stop inside a zone's diagonal; no leg flies it)
    assert np.array_equal(np.isfinite(got[~same]), np.isfinite(truth[~same]))
    ok = np.isfinite(truth) & ~same
    assert np.allclose(got[ok], truth[ok], rtol=1e-12, atol=1e-9)
    assert (~corner.free_stops).any() and (got[ok] > np.hypot(*(points[a] - points[b]).T)[ok]
                                           + 1e-6).any()  # some legs do bend
    rows = corner.rows(np.arange(40), np.arange(600))
    assert np.allclose(np.where(np.isfinite(rows), rows, -1),
                       np.where(np.isfinite(rows), matrix_legs.matrix[:40], -1))


def test_corner_legs_paths_and_subsets_are_the_checkers(mapped):
    points, airspace, _, corner = mapped
    pair = PairLegs(points, airspace)
    rng = np.random.default_rng(2)
    for a, b in rng.integers(0, len(points), (300, 2)):
        assert np.allclose(corner.path(a, b), pair.path(a, b))
    nodes = rng.permutation(len(points))[:150]
    sub = corner.subset(nodes)
    i, j = rng.integers(0, 150, 2000), rng.integers(0, 150, 2000)
    assert np.array_equal(sub.between(i, j), corner.between(nodes[i], nodes[j]),
                          equal_nan=True)
    again = sub.subset(np.arange(10))  # a subset of a subset reads the same arrays
    assert np.array_equal(again.between(np.arange(10), np.arange(10)[::-1]),
                          corner.between(nodes[:10], nodes[:10][::-1]))


def test_a_stops_clear_radius_is_free_of_every_zone(mapped):
    import shapely

    points, _, _, corner = mapped
    clear = corner._state[4]
    free = clear >= 0
    discs = shapely.buffer(shapely.points(points[free & (clear > 1)]), clear[free & (clear > 1)])
    assert shapely.covers(corner._free, discs).all()
    assert np.array_equal(free, corner.free_stops)


def test_the_kernels_zone_legs_are_the_legs_and_never_shorter(mapped):
    points, _, matrix_legs, corner = mapped
    g = corner.kernel_geometry()
    m = (g, calm_params(), np.ascontiguousarray(corner.corner_graph[0])[None])
    x, y = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
    rng = np.random.default_rng(3)
    pairs = rng.integers(0, len(points), (4000, 2))
    truth = corner.between(pairs[:, 0], pairs[:, 1])
    got = np.array([K.routes.zone_leg(a, b, x, y, m) for a, b in pairs])
    assert np.array_equal(np.isfinite(got), np.isfinite(truth))
    ok = np.isfinite(truth)
    assert np.allclose(got[ok], truth[ok], rtol=1e-12, atol=1e-9)
    clear = np.array([K.routes.zone_clear(a, b, x, y, g) for a, b in pairs[ok]])
    straight = np.hypot(*(points[pairs[ok, 0]] - points[pairs[ok, 1]]).T)
    assert not (clear & (truth[ok] > straight + 1e-6)).any()  # a clear leg is never bent
    assert clear.any() and (~clear).any()


@pytest.mark.parametrize("member", [None, 4])
def test_wind_energies_around_zones_are_the_dense_ones(mapped, member):
    points, airspace, matrix_legs, corner = mapped
    wind = Wind(RoundWind(WindVector(6.0, 250.0))).spread(2.0)
    s = generate_scenario("fig1", seed=1, targets=len(points) - 2, drones=2, rounds=1)
    drones = tuple(replace(d, max_airspeed_mps=16.0) for d in s.drones)
    args = (drones, s.energy, wind, np.zeros(len(points) - 2), np.ones((2, 1), dtype=bool))
    dense, large = WindCosts(matrix_legs, *args), WindCosts(corner, *args)
    assert dense.dense and not large.dense
    rng = np.random.default_rng(4)
    a, b = rng.integers(0, len(points), 5000), rng.integers(0, len(points), 5000)
    truth = dense.member_energy(0, a, b, member)
    got = large.member_energy(0, a, b, member)
    ok = np.isfinite(truth) & (a != b)
    assert np.array_equal(np.isfinite(got)[..., a != b], np.isfinite(truth)[..., a != b])
    assert np.allclose(got[..., ok], truth[..., ok], rtol=1e-9)
    # and the kernels' members, each leg apart
    params = large.kernel_params(0, 1.0, 9)
    chains = large.corner_chains(0)
    m = (corner.kernel_geometry(), params, np.ascontiguousarray(chains))
    x, y = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
    for k in np.flatnonzero(ok)[:400]:
        sums = np.zeros(9)
        K.routes._zone_add(a[k], b[k], x, y, m[0], m[1], m[2], sums, 1.0)
        want = dense.member_energy(0, a[k], b[k])
        assert np.allclose(sums, want, rtol=1e-9), k


def _large(monkeypatch, windy: bool):
    monkeypatch.setattr(distances, "MAX_AIRSPACE_STOPS", 0)
    s = generate_scenario("fig1", seed=5, targets=120, drones=3, rounds=3, no_fly=3)
    if windy:
        s = replace(s, wind=Wind(RoundWind(WindVector(5.0, 250.0))).spread(1.0),
                    drones=tuple(replace(d, max_airspeed_mps=16.0) for d in s.drones))
    return s


@pytest.mark.parametrize("windy", [False, True])
@pytest.mark.parametrize("method", ["ils", "gap"])
def test_plans_on_the_large_zoned_path_pass_the_checker(monkeypatch, windy, method):
    s = _large(monkeypatch, windy)
    assert isinstance(s.legs, CornerLegs) and s.legs.large
    options = {"iterations": 400, "seed": 1} if method == "ils" else {}
    result = solve(s, method, **options)
    report = check_plan(s, result.plan)
    assert report.ok, report
    from earlybird.model.metrics import compute_metrics

    covered = compute_metrics(s, result.plan.tours).total_coverage
    assert covered >= 0.5 * s.num_targets, covered


def test_a_method_that_needs_every_leg_refuses_a_large_zoned_map_in_one_line(monkeypatch):
    s = _large(monkeypatch, False)
    monkeypatch.setattr(distances, "MAX_CORNER_ROWS", 1000)
    with pytest.raises(InputError, match=r"no_fly: 123 stops around no-fly zones .* ils or gap"):
        solve(s, "tctpa")


def test_too_many_corners_for_the_memory_is_refused_in_one_line(monkeypatch, mapped):
    points, airspace, _, _ = mapped
    monkeypatch.setattr(distances, "MAX_CORNER_BYTES", 1000)
    with pytest.raises(InputError, match=r"no_fly: 600 stops and \d+ zone corners need .* "
                                         r"fewer vertices"):
        CornerLegs(points, airspace).build()


def test_wind_on_a_mid_sized_zoned_map_takes_the_corner_legs(monkeypatch):
    monkeypatch.setattr(wind_costs, "DENSE_WIND_BYTES", 0)
    s = generate_scenario("fig1", seed=5, targets=60, drones=2, rounds=2, no_fly=2)
    assert isinstance(s.legs, AirspaceLegs)  # still air: the matrix
    windy = replace(s, wind=Wind(RoundWind(WindVector(5.0, 250.0))).spread(1.0))
    assert isinstance(windy.legs, CornerLegs) and not windy.wind_costs.dense


@pytest.mark.parametrize("windy", [False, True])
def test_a_replan_on_the_large_zoned_path_passes_the_checker(monkeypatch, windy):
    from earlybird.operations.planning import plan_mission
    from earlybird.operations.replan import Events, replan

    s = _large(monkeypatch, windy)
    first = plan_mission(s, "ils", iterations=300)
    events: tuple[dict, ...] = (
        {"type": "drone_lost", "drone": s.drones[1].id},
        {"type": "targets_added", "targets": [{"id": "new", "xy": [10.0, 10.0]}]})
    if windy:
        events += ({"type": "wind", "wind": {"speed_mps": 4.0, "from_deg": 180.0}},)
    out = replan(s, first.plan, Events(after_round=1, events=events), method="ils")
    assert isinstance(out.scenario.legs, CornerLegs)
    report = check_plan(out.scenario, out.result.plan)
    assert report.ok, report


def test_a_second_map_of_the_same_airspace_reuses_the_rows_it_shares(mapped, monkeypatch):
    points, airspace, _, corner = mapped
    corner.build()
    distances._BUILT[airspace] = corner
    rng = np.random.default_rng(9)
    again = np.vstack([points[rng.permutation(len(points))[:400]], [[500.5, 20.25]]])
    computed = []
    rows = CornerLegs._corner_rows

    def counted(self, stops, *args):
        computed.append(len(stops))
        return rows(self, stops, *args)

    monkeypatch.setattr(CornerLegs, "_corner_rows", counted)
    reused = CornerLegs(again, airspace)
    reused.build()
    assert computed == [1]  # the new point's row alone
    monkeypatch.undo()
    distances._BUILT.pop(airspace, None)  # a fresh build, for the truth
    fresh = CornerLegs(again, airspace)
    fresh.build()
    for got, want in zip(reused._state, fresh._state, strict=True):
        assert np.array_equal(got, want)


@pytest.mark.parametrize("windy", [False, True])
def test_bounds_of_a_large_zoned_map_need_no_leg_around_a_zone(monkeypatch, windy):
    from earlybird.bounds.all_tours import all_tours_bound

    s = _large(monkeypatch, windy)
    plan = solve(s, "ils", iterations=300, seed=1)
    fresh = _large(monkeypatch, windy)
    bound = all_tours_bound(fresh, time_limit=20)
    assert "_state" not in fresh.legs.__dict__  # the relaxation dropped the zones
    assert bound.value >= plan.objective - 1e-6
