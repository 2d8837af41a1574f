"""Landing elsewhere (formats.md, "Optional keys: landing elsewhere"): flights
that end at a recovery point, in the metrics, every solver, the bounds, the
checker, replans, the simulator, files and missions."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from earlybird.check import check_plan
from earlybird.io.formats import scenario_from_dict, scenario_to_dict
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import flight_stats
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.solvers import solve
from tests.conftest import exhaustive_optimum


def _landing(seed: int = 0, targets: int = 30, zones: int = 0, **kw) -> Scenario:
    s = generate_scenario("fig1", seed=seed, targets=targets, drones=2, rounds=2,
                          battery=kw.pop("battery", 1500.0), no_fly=zones, **kw)
    side = 600.0
    drones = tuple(replace(d, landing=(side - d.depot[0], side + 40.0)) for d in s.drones)
    return replace(s, drones=drones)


def _hilly_landing(seed: int, targets: int, **kw) -> Scenario:
    """Landing points over hills, one higher and one lower than its depot."""
    from earlybird.model.energy import LinearEnergy
    from tests.model.test_terrain import hills

    side = kw.pop("side_m", 600.0)
    s = generate_scenario("fig1", seed=seed, targets=targets, drones=2, rounds=2,
                          battery=kw.pop("battery", 1500.0), side_m=side, **kw)
    drones = tuple(replace(d, landing=(side - d.depot[0], side - 40.0)) for d in s.drones)
    return replace(s, drones=drones, terrain=hills(side=side, relief=80.0, seed=seed),
                   energy=LinearEnergy(1.0, 1.0, climb_cost=4.0, descent_cost=1.0))


def test_a_flight_ends_at_its_landing_point_in_every_metric():
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 1000.0, 10.0, landing=(300.0, 0.0)),),
                 targets=(Target("t", (0.0, 100.0), hover_s=5.0),), rounds=1)
    stats = flight_stats(s, 0, [0])
    assert stats.distance_m == pytest.approx(100.0 + math.hypot(300.0, 100.0))
    assert stats.duration_s == pytest.approx(stats.distance_m / 10.0 + 5.0)
    assert stats.energy == pytest.approx(5.0 + stats.distance_m)
    # depot -> t -> landing is the cheapest flight through t: reachable iff it fits
    short = replace(s, drones=(replace(s.drones[0], battery=stats.energy - 1.0),))
    assert not short.reachable.any() and s.reachable.all()
    assert s.end_node(0) == 2 and list(s.flight_nodes(0, [0])) == [1, 0, 2]


@pytest.mark.parametrize("method", ["ils", "gap", "opt", "tctpa"])
@pytest.mark.parametrize("case", ["flat", "zones", "terrain"])
def test_every_solver_plans_what_the_checker_accepts_with_landing_points(method, case):
    s = (_hilly_landing(2, 14) if case == "terrain" else
         _landing(1, targets=16, zones=2 if case == "zones" else 0))
    extra = {"iterations": 1500} if method == "ils" else {}
    result = solve(s, method, seed=0, time_limit=20, **extra)
    report = check_plan(s, result.plan)
    assert report.ok, report.problems
    assert result.objective > 0
    assert result.plan.metrics.energy_total == pytest.approx(report.metrics.energy_total)
    # and they fly to the landing point: a plan made as if flights came home
    # would have other energies (the checker recomputes them)
    home = replace(s, drones=tuple(replace(d, landing=None) for d in s.drones))
    assert result.plan.metrics.energy_total != pytest.approx(
        check_plan(home, result.plan).metrics.energy_total)


@pytest.mark.parametrize(("seed", "terrain"), [(0, False), (1, False), (2, False),
                                             (0, True), (1, True)])
def test_bounds_stay_above_the_exhaustive_optimum_with_landing_points(seed, terrain):
    from earlybird.bounds.all_tours import all_tours_bound
    from earlybird.bounds.route import route_bound
    from earlybird.bounds.tour_lp import tour_lp_bound

    s = (_hilly_landing(seed, 6, battery=1300.0, side_m=400.0) if terrain else
         _landing(seed, targets=6, battery=1300.0, side_m=400.0))
    optimum = exhaustive_optimum(s)
    assert optimum > 0
    tol = 1e-6 * max(1.0, optimum)
    assert all_tours_bound(s).value >= optimum - tol
    assert route_bound(s, time_limit=30).value >= optimum - tol
    assert tour_lp_bound(s, time_limit=30).value >= optimum - tol
    # and the planners reach the optimum on instances this small
    assert solve(s, "ils", seed=0, iterations=2000).objective == pytest.approx(optimum)


def test_bounds_price_open_flights_not_round_trips_on_larger_batteries():
    """The all-tours and route bounds price the flights as they end (at the
    landing point: shares and ends of all_tours' "Landing elsewhere", the
    route bound's legs into the landing point), which is tighter than the
    relaxation to round trips on batteries larger by the way home
    (relaxation._landing_free) and still above the exhaustive optimum. An
    open flight's target set is a round trip's of the relaxation (the
    triangle inequality), so the route bound's LP over open flights is at
    most the relaxation's."""
    from earlybird.bounds.all_tours import all_tours_bound
    from earlybird.bounds.relaxation import _landing_free
    from earlybird.bounds.route import route_bound

    tighter = 0
    for seed in range(4):
        s = generate_scenario("fig1", seed=seed, targets=8, drones=2, rounds=1,
                              battery=600.0, side_m=400.0)
        s = replace(s, drones=tuple(replace(d, landing=(400.0 - d.depot[0], 440.0))
                                    for d in s.drones))
        closed = _landing_free(s)
        optimum = exhaustive_optimum(s)
        open_route, closed_route = route_bound(s, time_limit=30), route_bound(closed,
                                                                               time_limit=30)
        assert open_route.proven and closed_route.proven
        assert optimum - 1e-6 <= open_route.value <= closed_route.value + 1e-6
        at = all_tours_bound(s).value
        assert optimum - 1e-6 <= at
        tighter += open_route.value < closed_route.value - 1e-6
    assert tighter >= 2  # (seeds 0, 1 and 3: the open bound is the optimum, 7, 6, 7 < 8)


def test_landing_points_are_read_written_and_refused_where_they_cannot_be():
    s = _landing(0, targets=5)
    data = json.loads(json.dumps(scenario_to_dict(s)))
    assert data["drones"][0]["landing"] == list(s.drones[0].landing)
    back = scenario_from_dict(data, "s.json")
    assert back.drones == s.drones
    from earlybird.errors import InputError

    bad = json.loads(json.dumps(data))
    bad["drones"][1]["landing"] = [1.0]
    with pytest.raises(InputError, match=r"s.json: drones\[1\].landing: expected \[x, y\]"):
        scenario_from_dict(bad, "s.json")
    windy = json.loads(json.dumps(data))
    windy["wind"] = {"speed_mps": 4.0, "from_deg": 90.0}
    with pytest.raises(InputError, match="landing: flights that end away from the depot in "
                                         "wind come in a later version"):
        scenario_from_dict(windy, "s.json")
    zoned = _landing(0, targets=5, zones=1)
    zone = zoned.airspace.no_fly[0]
    inside = tuple(sum(c) / len(zone.polygon) for c in zip(*zone.polygon, strict=True))
    with pytest.raises(ValueError, match=r"drone 'u1': landing \[.*\] is inside no-fly zone"):
        replace(zoned, drones=(replace(zoned.drones[0], landing=inside), *zoned.drones[1:]))


def test_chao_sets_4_to_6_format_reads_the_end_point_as_landing(tmp_path):
    from earlybird.io.top import read_top

    text = "n 5\nm 2\ntmax 30\n0 0 0\n5 5 10\n10 0 20\n5 -5 15\n20 0 0\n"
    (tmp_path / "p4.2.x.txt").write_text(text)
    s = read_top(tmp_path / "p4.2.x.txt")
    assert [d.landing for d in s.drones] == [(20.0, 0.0)] * 2
    assert s.num_targets == 3
    result = solve(s, "ils", iterations=500)
    assert check_plan(s, result.plan).ok
    assert result.objective == pytest.approx(exhaustive_optimum(s))


def test_a_replan_with_landing_points_keeps_the_flown_round_and_passes_the_checker():
    s = _landing(3, targets=30)
    first = solve(s, "gap")
    history = [tuple(r[:1]) for r in first.plan.tours]
    again = solve(s, "ils", history=history, fixed_rounds=1, iterations=500, time_limit=20)
    assert [tuple(r[:1]) for r in again.plan.tours] == history
    assert check_plan(s, again.plan).ok


def test_a_mission_flown_without_faults_lands_where_planned():
    from earlybird.operations.simulate import Faults, simulate_mission

    s = _landing(4, targets=30)
    plan = solve(s, "gap")
    outcome = simulate_mission(s, Faults(), "static", method="gap")
    assert outcome.crashes == 0 and outcome.aborted == 0
    assert outcome.weighted_coverage == pytest.approx(plan.objective)


def _real_clients_land(s: Scenario, plan, tmp_path) -> None:
    """MAVSDK imports the QGC missions written to ``tmp_path / "qgc"`` and
    pymavlink the WPL ones, each ending with MAV_CMD_NAV_LAND."""
    from pymavlink import mavwp

    from earlybird.io.export import MAV_CMD_NAV_LAND, export_plan
    from tests.conftest import mavsdk_import

    imported = mavsdk_import(tmp_path / "qgc")
    assert all(r["commands"][-1] == MAV_CMD_NAV_LAND for r in imported)
    for path in export_plan(s, plan, "wpl", tmp_path / "wpl"):
        loader = mavwp.MAVWPLoader()
        count = loader.load(str(path))
        assert loader.wp(count - 1).command == MAV_CMD_NAV_LAND


def test_missions_land_at_the_landing_point_and_import_in_mavsdk_and_pymavlink(tmp_path):
    pytest.importorskip("pyproj")
    pytest.importorskip("mavsdk")

    from earlybird.io.export import MAV_CMD_NAV_LAND, export_plan
    from earlybird.io.geo import read_geojson, scenario_to_geojson, to_lonlat

    s = replace(_landing(5, targets=20), geo_origin=(8.54, 47.37))
    plan = solve(s, "ils", iterations=500).plan
    files = export_plan(s, plan, "qgc", tmp_path / "qgc")
    ends = to_lonlat(s, s.landing_xy)
    for path, (u, _, _) in zip(files, plan.flights(), strict=True):
        items = json.loads(path.read_text())["mission"]["items"]
        last = items[-1]
        assert last["command"] == MAV_CMD_NAV_LAND
        assert last["params"][4:6] == pytest.approx([ends[u][1], ends[u][0]], abs=1e-9)
    _real_clients_land(s, plan, tmp_path)
    # GeoJSON: a Point with role landing and its depot's id, both ways
    geo = scenario_to_geojson(s)
    points = [f for f in geo["features"] if f["properties"].get("role") == "landing"]
    assert [p["properties"]["depot"] for p in points] == [d.id for d in s.drones]
    (tmp_path / "m.geojson").write_text(json.dumps(geo))
    back = read_geojson(tmp_path / "m.geojson")
    for a, b in zip(back.drones, s.drones, strict=True):
        assert (back.landing_xy - back.depot_xy[:1])[0] == pytest.approx(
            (s.landing_xy - s.depot_xy[:1])[0], abs=0.05)
        assert a.landing is not None and b.landing is not None
    geo["features"].append({"type": "Feature", "properties": {"role": "landing",
                                                              "depot": "nobody"},
                            "geometry": {"type": "Point", "coordinates": [8.54, 47.37]}})
    (tmp_path / "bad.geojson").write_text(json.dumps(geo))
    from earlybird.errors import InputError

    with pytest.raises(InputError, match="depot 'nobody' is not a depot of the map"):
        read_geojson(tmp_path / "bad.geojson")


def test_the_report_and_kml_draw_the_landing_points(tmp_path):
    from earlybird.io.export import plan_kml
    from earlybird.report import plan_report_html

    s = replace(_landing(6, targets=15), geo_origin=(8.54, 47.37))
    plan = solve(s, "gap").plan
    page = plan_report_html(s, plan)
    assert '"landing":[' in page and "class: 'landing'" in page
    assert plan_kml(s, plan).count("landing point of") == s.num_drones


def test_the_plan_geojson_has_launch_and_landing_points_and_flights_end_there():
    shapely = pytest.importorskip("shapely.geometry")
    from earlybird.io.export import plan_geojson
    from earlybird.io.geo import to_lonlat

    s = replace(_landing(6, targets=15), geo_origin=(8.54, 47.37))
    plan = solve(s, "gap").plan
    features = plan_geojson(s, plan)["features"]
    by_role = {}
    for f in features:
        by_role.setdefault(f["properties"].get("role"), []).append(f)
    assert [f["properties"]["id"] for f in by_role["depot"]] == [d.id for d in s.drones]
    ends = to_lonlat(s, s.landing_xy)
    assert [f["properties"]["depot"] for f in by_role["landing"]] == [d.id for d in s.drones]
    for u, f in enumerate(by_role["landing"]):
        assert shapely.shape(f["geometry"]).distance(shapely.Point(ends[u])) < 1e-9
    lines = [f for f in features if f["geometry"]["type"] == "LineString"]
    assert lines
    for f in lines:
        u = next(k for k, d in enumerate(s.drones) if d.id == f["properties"]["drone"])
        assert shapely.Point(f["geometry"]["coordinates"][-1]).distance(
            shapely.Point(ends[u])) < 1e-9


@pytest.mark.parametrize("method", ["ils", "gap", "opt"])
def test_solvers_plan_open_flights_not_round_trips_cut_short(method):
    """Targets strung along the way from the depot to a landing point 900 m
    off, on a battery of 1000 m: every one fits in one open flight, while a
    round trip reaches only those within 500 m (a solver planning round
    trips and cutting them at the battery would miss the far half)."""
    targets = tuple(Target(f"t{k}", (100.0 * k, 20.0 * (-1) ** k)) for k in range(1, 9))
    s = Scenario(drones=(Drone("u", (0.0, 0.0), 1000.0, 10.0, landing=(900.0, 0.0)),),
                 targets=targets, rounds=1, weights="tc")
    result = solve(s, method, seed=0, **({"iterations": 500} if method == "ils" else {}))
    assert result.objective == pytest.approx(8.0)
    assert check_plan(s, result.plan).ok


def test_bad_landing_inputs_are_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    from earlybird.cli import main
    from earlybird.io.formats import write_scenario
    from earlybird.solvers import _view

    s = _landing(0, targets=12)
    data = scenario_to_dict(s)
    cases = {"wind": lambda d: d.update(wind={"speed_mps": 4.0, "from_deg": 90.0}),
             "point": lambda d: d["drones"][0].update(landing=[1.0, "x"])}
    for name, change in cases.items():
        bad = json.loads(json.dumps(data))
        change(bad)
        (tmp_path / f"{name}.json").write_text(json.dumps(bad))
        assert main(["plan", str(tmp_path / f"{name}.json"), "-o", str(tmp_path / "p.json")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and f"{name}.json" in err and "landing" in err, err
    # over terrain, a landing point with no ground under it
    off = scenario_to_dict(_hilly_landing(2, 10))
    off["drones"][0]["landing"] = [5000.0, 5000.0]
    (tmp_path / "off.json").write_text(json.dumps(off))
    assert main(["plan", str(tmp_path / "off.json"), "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "off.json" in err and "landing [5000.0, 5000.0] has no " \
        "ground height" in err, err
    # too many stops for the landing view: gap refuses at once, with the size
    write_scenario(s, tmp_path / "s.json")
    monkeypatch.setattr(_view, "MAX_VIEW_STOPS", 10)
    assert main(["plan", str(tmp_path / "s.json"), "--algorithm", "gap",
                 "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "drones[].landing: 14 stops" in err and "GiB of leg lengths" in err
    assert not (tmp_path / "p.json").exists()
    # ils (the default) ends its routes at the landing points itself: no view, no
    # GaP start (the lanes' and insertion's), a plan the checker accepts
    assert main(["plan", str(tmp_path / "s.json"), "--iterations", "500",
                 "-o", str(tmp_path / "p.json")]) == 0
    capsys.readouterr()
    assert main(["check", str(tmp_path / "s.json"), str(tmp_path / "p.json")]) == 0
    plan = json.loads((tmp_path / "p.json").read_text())
    assert plan["metrics"]["weighted_coverage"] > 0


def test_an_open_flight_costs_in_the_planning_view_what_it_costs_over_terrain():
    """Open flights over terrain: climbed - descended is the rise from the depot
    to the landing point, so the view's batteries pay (c + d) agl + (c - d)
    rise / 2 and its legs the variations as for closed flights (model.terrain,
    "Open flights"): each flight's energy is the same in both."""
    from earlybird.solvers._view import planning_view

    s = _hilly_landing(1, 30)
    rise = s.terrain.ground(s.landing_xy) - s.terrain.ground(s.depot_xy)
    assert abs(rise).min() > 1.0  # (the landing points are not at the depots' height)
    view = planning_view(s)
    assert view.terrain is None and not view.has_landing
    rng = np.random.default_rng(4)
    reachable = np.flatnonzero(s.reachable.any(axis=0))
    for _ in range(25):
        flight = rng.choice(reachable, size=rng.integers(1, 7), replace=False)
        u = int(rng.integers(2))
        exact = flight_stats(s, u, flight)
        planned = flight_stats(view, u, flight)
        lift = s.drones[u].battery - view.drones[u].battery
        assert planned.worst_energy + lift == pytest.approx(exact.worst_energy, rel=1e-9)


def test_missions_over_terrain_fly_to_the_landing_point_above_the_ground_and_land(tmp_path):
    """QGC missions over terrain to a landing point: every waypoint at the ground
    + agl_m (AMSL), the last one over the landing point, then NAV_LAND there
    at the ground's height; MAVSDK and pymavlink import them."""
    pytest.importorskip("pyproj")
    pytest.importorskip("mavsdk")

    from earlybird.io.export import MAV_CMD_NAV_LAND, MAV_CMD_NAV_WAYPOINT, export_plan
    from earlybird.io.geo import to_lonlat

    s = replace(_hilly_landing(2, 14), geo_origin=(8.54, 47.37))
    plan = solve(s, "ils", iterations=1000).plan
    assert check_plan(s, plan).ok
    files = export_plan(s, plan, "qgc", tmp_path / "qgc")
    ends = to_lonlat(s, s.landing_xy)
    ground = s.terrain.ground(s.landing_xy)
    for path, (u, _, _) in zip(files, plan.flights(), strict=True):
        items = json.loads(path.read_text())["mission"]["items"]
        last, over = items[-1], [i for i in items if i["command"] == MAV_CMD_NAV_WAYPOINT][-1]
        assert last["command"] == MAV_CMD_NAV_LAND
        assert last["params"][4:6] == pytest.approx([ends[u][1], ends[u][0]], abs=1e-9)
        assert last["params"][6] == pytest.approx(ground[u], abs=1e-6)
        assert over["params"][4:6] == pytest.approx(last["params"][4:6], abs=1e-9)
        assert over["params"][6] == pytest.approx(ground[u] + s.terrain.agl_m, abs=1e-6)
    _real_clients_land(s, plan, tmp_path)


def test_drones_of_one_depot_landing_apart_never_swap_flights_in_the_recombination():
    """ils's pool of flights (one round: recombination on) keys a flight by its
    start and its end: two drones launched together that land at opposite
    ends of the map fly different flights, and the recombined plan passes
    check."""
    s = generate_scenario("fig1", seed=4, targets=40, drones=2, rounds=1, battery=1400.0)
    depot = (300.0, 0.0)
    drones = (replace(s.drones[0], depot=depot, landing=(-100.0, 500.0)),
              replace(s.drones[1], depot=depot, landing=(700.0, 500.0)))
    s = replace(s, drones=drones)
    from earlybird.solvers._pool import FlightPool

    assert FlightPool(s, 1).depot_of == [0, 1]  # not one class: their flights differ
    assert FlightPool(replace(s, drones=tuple(replace(d, landing=(-100.0, 500.0))
                                              for d in drones)), 1).depot_of == [0, 0]
    for seed in range(3):
        result = solve(s, "ils", seed=seed, restarts=4, iterations=3000)
        report = check_plan(s, result.plan)
        assert report.ok, report.problems
