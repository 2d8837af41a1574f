"""Wind (formats.md, "Optional keys: wind"): reading, leg energies, the
checker, every solver and every bound with directed legs."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from earlybird.check import Kind, check_plan
from earlybird.errors import InputError
from earlybird.io.formats import scenario_from_dict, scenario_to_dict
from earlybird.io.wind import wind_from_dict
from earlybird.model.energy import RotaryWingEnergy
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import compute_metrics, flight_stats
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.wind import RoundWind, Wind, WindVector
from earlybird.solvers import solve
from tests.conftest import exhaustive_optimum


def _scenario(wind=None, **drone) -> Scenario:
    return Scenario(
        drones=(Drone("u1", (0.0, 0.0), 10_000.0, 8.0, **drone),),
        targets=(Target("east", (1000.0, 0.0)), Target("north", (0.0, 1000.0))),
        rounds=2, wind=wind)


def _wind(speed, from_deg, ensemble=()) -> Wind:
    return Wind(RoundWind(WindVector(speed, from_deg),
                          tuple(WindVector(s, d) for s, d in ensemble)))


def test_airspeeds_and_lengths_follow_the_wind_triangle():
    # wind from the west (270) blows east: a tailwind out east, a headwind back
    s = _scenario(_wind(2.0, 270.0))
    out, back = s.wind_costs.leg_energy(0, [2], [0])[0, 0], s.wind_costs.leg_energy(
        0, [0], [2])[0, 0]
    assert out == pytest.approx(1000.0 * (8 - 2) / 8)
    assert back == pytest.approx(1000.0 * (8 + 2) / 8)
    north = s.wind_costs.leg_energy(0, [2], [1])[0, 0]  # crosswind: crab into it
    assert north == pytest.approx(1000.0 * math.hypot(8, 2) / 8)


def test_a_flight_and_its_reverse_cost_differently_but_take_as_long():
    s = _scenario(_wind(3.0, 200.0))
    ahead, behind = flight_stats(s, 0, [0, 1]), flight_stats(s, 0, [1, 0])
    assert ahead.energy != pytest.approx(behind.energy)
    assert ahead.duration_s == pytest.approx(behind.duration_s)  # ground speed is fixed
    calm = flight_stats(_scenario(), 0, [0, 1])
    assert ahead.duration_s == pytest.approx(calm.duration_s)


def test_the_direction_is_where_the_wind_comes_from():
    assert WindVector(5.0, 0.0).velocity == pytest.approx((0.0, -5.0))  # from north: south
    assert WindVector(5.0, 90.0).velocity == pytest.approx((-5.0, 0.0))  # from east: west


def test_wind_round_trips_through_the_scenario_json():
    wind = Wind(RoundWind(WindVector(6.0, 250.0), (WindVector(9.0, 230.0),)),
                by_round=(RoundWind(WindVector(1.0, 10.0)),
                          RoundWind(WindVector(2.0, 20.0), (WindVector(3.0, 30.0),))))
    s = _scenario(wind, max_airspeed_mps=20.0)
    data = json.loads(json.dumps(scenario_to_dict(s)))
    assert data["wind"]["by_round"][1]["ensemble"] == [{"speed_mps": 3.0, "from_deg": 30.0}]
    assert data["drones"][0]["max_airspeed_mps"] == 20.0
    back = scenario_from_dict(data)
    assert back.wind == wind and back.drones == s.drones


@pytest.mark.parametrize("wind, message", [
    ({"speed_mps": -1.0, "from_deg": 0.0}, "wind.speed_mps: must be a number in [0, 100] m/s, "
                                           "got -1"),
    ({"speed_mps": 1e308, "from_deg": 0.0}, "wind.speed_mps: must be a number in [0, 100] m/s"),
    ({"speed_mps": 5.0, "from_deg": 360.0}, "wind.from_deg: must be in [0, 360), got 360"),
    ({"speed_mps": 5.0}, "wind.from_deg: missing"),
    ({"speed_mps": 1.0, "from_deg": 0.0, "by_round": [{}]},
     "wind.by_round: needs one wind per round (2), got 1"),
    ({"speed_mps": 1.0, "from_deg": 0.0, "ensemble": [{"speed_mps": "x"}]},
     "wind.ensemble[0].speed_mps: must be a number in [0, 100] m/s"),
    ({"speed_mps": 1.0, "from_deg": 0.0, "ensemble": [{"speed_mps": 1e300, "from_deg": 0}]},
     "wind.ensemble[0].speed_mps: must be a number in [0, 100] m/s, got 1e+300"),
    ({"speed_mps": 1.0, "from_deg": 0.0, "gust": 3}, "wind: unknown key(s) gust"),
    ({"speed_mps": 21.0, "from_deg": 0.0}, "wind: 21 m/s (round 1) is faster than every "
                                           "drone can fly against"),
    ({"speed_mps": 1.0, "from_deg": 0.0, "by_round": [{"speed_mps": 21.0, "from_deg": 0.0},
                                                      {"speed_mps": 22.0, "from_deg": 0.0}]},
     "faster than every drone can fly against (max_airspeed_mps) and so is every round's"),
])
def test_bad_wind_is_one_line_naming_the_field(wind, message):
    data = scenario_to_dict(_scenario(max_airspeed_mps=20.0))
    data["wind"] = wind
    with pytest.raises(InputError) as err:
        scenario_from_dict(data, "s.json")
    assert str(err.value).startswith("s.json: ") and message in str(err.value)
    assert "\n" not in str(err.value)


def test_max_airspeed_below_the_ground_speed_is_refused():
    with pytest.raises(ValueError, match="max_airspeed_mps must be a number >= speed_mps"):
        Drone("u1", (0.0, 0.0), 1.0, 8.0, max_airspeed_mps=7.0)


def test_check_prices_every_member_and_reports_which_fails():
    # 2000 m out and back north: calm 2000; a 4 m/s member from the east is a
    # crosswind both ways (out and back against a head- and tailwind would cancel)
    s = _scenario(_wind(0.0, 0.0, ensemble=[(4.0, 90.0)]))
    s = replace(s, drones=(replace(s.drones[0], battery=2100.0),))
    stats = flight_stats(s, 0, [1])
    assert stats.energy == pytest.approx(2000.0)  # the nominal (calm) member
    assert stats.worst_energy == pytest.approx(2 * 1000 * math.hypot(8, 4) / 8)
    plan = {"format": "earlybird.plan/1", "scenario": s.name,
            "tours": [{"drone": "u1", "rounds": [["north"], []]}]}
    report = check_plan(s, plan)
    found = [v for v in report.problems if v.kind in (Kind.BATTERY, Kind.WIND)]
    assert [v.kind for v in found] == [Kind.BATTERY]
    assert "ensemble member 1" in found[0].message and "nominal" not in found[0].message
    assert compute_metrics(s, [[[1], []]]).energy_total == pytest.approx(2000.0)


def test_a_leg_above_the_airspeed_limit_cannot_be_flown():
    s = _scenario(_wind(3.0, 90.0), max_airspeed_mps=10.0)  # east needs 11 m/s of air
    assert not np.isfinite(flight_stats(s, 0, [0]).worst_energy)
    report = check_plan(s, {"format": "earlybird.plan/1", "scenario": s.name,
                            "tours": [{"drone": "u1", "rounds": [["east"], []]}]})
    assert [v.kind for v in report.problems if v.kind in (Kind.BATTERY, Kind.WIND)] == [
        Kind.WIND]
    assert np.isfinite(flight_stats(s, 0, [1]).worst_energy)  # north: sqrt(64 + 9) < 10


def test_rotary_wing_power_at_the_airspeed_and_hover_at_the_wind_speed():
    energy = RotaryWingEnergy()
    drone = Drone("u1", (0.0, 0.0), 89.0, 10.0)
    a, b = energy.linear_coefficients(drone)
    assert energy.hover_rate(0.0, drone) == pytest.approx(a)  # calm: the same numbers
    assert energy.ground_metre_rate(10.0, drone) == pytest.approx(b)
    scale = 1 / (3600 * energy.efficiency * (1 - energy.reserve))
    assert energy.hover_rate(5.0, drone) == pytest.approx(energy.power_w(5.0) * scale)
    s = Scenario(drones=(drone,), targets=(Target("t", (500.0, 0.0), hover_s=30.0),),
                 rounds=1, energy=energy, wind=_wind(5.0, 90.0))
    expected = (energy.power_w(5.0) * 30 + energy.power_w(15.0) * 50
                + energy.power_w(5.0) * 50) * scale
    assert flight_stats(s, 0, [0]).energy == pytest.approx(expected)


def test_a_wind_event_replaces_the_later_rounds():
    wind = _wind(2.0, 10.0)
    later = wind_from_dict({"speed_mps": 7.0, "from_deg": 100.0}, 3)
    merged = wind.with_rounds_from(2, later, 5)
    assert [merged.at(k).nominal.speed_mps for k in range(5)] == [2.0, 2.0, 7.0, 7.0, 7.0]


def _windy(seed: int, targets: int = 6, *, ensemble=True, by_round=False) -> Scenario:
    s = generate_scenario("fig1", seed=seed, targets=targets, drones=2, rounds=2,
                          battery=1500.0, side_m=400.0)
    members = [(5.0, (seed * 37.0 + 40) % 360)] if ensemble else []
    wind = _wind(3.0, (seed * 53.0) % 360, members)
    if by_round:
        wind = Wind(wind.nominal, (wind.nominal, RoundWind(WindVector(4.0, 0.0))))
    return replace(s, wind=wind)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bounds_stay_above_the_windy_optimum(seed):
    from earlybird.bounds.all_tours import all_tours_bound
    from earlybird.bounds.route import route_bound
    from earlybird.bounds.tour_lp import tour_lp_bound

    s = _windy(seed)
    optimum = exhaustive_optimum(s)  # every member: conftest's feasible_flights
    assert optimum > 0
    tol = 1e-6 * max(1.0, optimum)
    assert all_tours_bound(s).value >= optimum - tol
    assert route_bound(s, time_limit=30).value >= optimum - tol
    assert tour_lp_bound(s, time_limit=30).value >= optimum - tol


@pytest.mark.parametrize("method", ["ils", "gap", "opt", "tctpa"])
@pytest.mark.parametrize("by_round", [False, True])
def test_every_solver_plans_what_the_checker_accepts_in_wind(method, by_round):
    from earlybird.solvers import solve

    s = _windy(4, targets=14, by_round=by_round)
    # (ils given its iterations: with a time limit alone it would search until the deadline)
    extra = {"iterations": 3000} if method == "ils" else {}
    result = solve(s, method, seed=0, time_limit=20, **extra)
    report = check_plan(s, result.plan)
    assert report.ok, report.problems
    assert result.objective > 0


def test_planning_in_wind_beats_the_calm_plan_that_fails_in_it():
    from earlybird.solvers import solve

    calm = generate_scenario("fig1", seed=5, targets=30, drones=2, rounds=3)
    windy = replace(calm, wind=_wind(5.0, 90.0, [(7.0, 60.0)]))
    calm_plan = solve(calm, "ils", seed=0).plan
    failed = [v for v in check_plan(windy, calm_plan).problems if v.kind == Kind.BATTERY]
    assert failed  # the still-air plan does not come back in this wind
    windy_plan = solve(windy, "ils", seed=0)
    assert check_plan(windy, windy_plan.plan).ok
    assert windy_plan.objective <= solve(calm, "ils", seed=0).objective + 1e-9


def test_ils_2opt_uses_the_cheaper_direction():
    # one drone, targets on a ring, strong wind: the flight ils keeps costs no
    # more than the same targets flown the other way round
    from earlybird.solvers import solve

    ring = tuple(Target(f"t{k}", (500 * math.cos(a), 500 + 500 * math.sin(a)))
                 for k, a in enumerate(np.linspace(0, 2 * math.pi, 9)[:-1]))
    s = Scenario(drones=(Drone("u1", (0.0, 0.0), 20_000.0, 8.0),), targets=ring, rounds=1,
                 wind=_wind(6.0, 300.0))
    flight = solve(s, "ils", seed=0).plan.tours[0][0]
    assert len(flight) == len(ring)
    assert flight_stats(s, 0, flight).energy <= flight_stats(s, 0, flight[::-1]).energy + 1e-6


def test_same_seed_same_plan_in_wind():
    from earlybird.solvers import solve

    s = _windy(6, targets=20)
    assert solve(s, "ils", seed=3).plan.tours == solve(s, "ils", seed=3).plan.tours


def test_wind_with_no_fly_zones_prices_each_piece_of_the_detour():
    s = generate_scenario("fig1", seed=2, targets=10, drones=2, rounds=2, no_fly=2)
    s = replace(s, wind=_wind(4.0, 45.0))
    legs = s.legs
    bent = [(a, b) for a in range(s.num_targets) for b in range(s.num_targets)
            if len(legs.path(a, b)) > 2]
    assert bent, "the zones bend no leg: pick another seed"
    a, b = bent[0]
    # the oracle: the same path flown as straight legs between its corners in
    # a scenario with no zones (no bending code involved)
    path = legs.path(a, b)
    waypoints = tuple(Target(f"w{i}", (float(x), float(y))) for i, (x, y) in enumerate(path))
    flat = replace(s, targets=waypoints, airspace=None)
    hops = np.arange(len(path) - 1)
    expected = flat.wind_costs.leg_energy(0, hops, hops + 1).sum(axis=1)
    assert s.wind_costs.leg_energy(0, [a], [b])[:, 0] == pytest.approx(expected, rel=1e-12)
    calm = replace(s, wind=_wind(0.0, 0.0))  # and in still air: the calm energy of its length
    assert calm.wind_costs.leg_energy(0, [a], [b])[0, 0] == pytest.approx(
        float(s.energy.tour_energy(float(legs.between(a, b)), 0.0, s.drones[0])), rel=1e-9)
    # the whole matrix (built along the corner graph's trees) agrees leg by leg
    n = s.legs.num_nodes
    rows, cols = np.divmod(np.arange(n * n), n)
    off = rows != cols
    np.testing.assert_allclose(s.wind_costs.member_matrices(0)[:, rows[off], cols[off]],
                               s.wind_costs.leg_energy(0, rows[off], cols[off]), rtol=1e-12)
    from earlybird.solvers import solve

    assert check_plan(s, solve(s, "ils", seed=0).plan).ok


def test_airspeeds_and_lengths_satisfy_the_triangle_inequality_in_uniform_wind():
    # docs/wind.md proves it; pruning and the maximal windows rely on it
    from earlybird.model.wind import airspeeds_and_lengths

    rng = np.random.default_rng(0)
    for _ in range(20):
        w = WindVector(float(rng.uniform(0, 12)), float(rng.uniform(0, 360)))
        d1, d2 = rng.normal(size=(2, 5000, 2)) * 100

        def f(d, w=w):
            speed, length = airspeeds_and_lengths(d, 8.0, np.array([w.velocity]))
            return (speed[0] * length / 8.0)

        assert np.all(f(d1 + d2) <= f(d1) + f(d2) + 1e-9)


def test_replan_takes_a_wind_event_for_the_rounds_left():
    from earlybird.operations.replan import events_from_dict, replan
    from earlybird.solvers import solve

    s = generate_scenario("fig1", seed=7, targets=25, drones=2, rounds=3)
    plan = solve(s, "ils", seed=0).plan
    events = events_from_dict({"format": "earlybird.events/1", "after_round": 1, "events": [
        {"type": "wind", "wind": {"speed_mps": 6.0, "from_deg": 180.0,
                                  "ensemble": [{"speed_mps": 8.0, "from_deg": 200.0}]}},
        {"type": "flown", "drone": "u1", "round": 1, "inspected": list(
            s.targets[i].id for i in plan.tours[0][0]), "energy_used": 1234.5,
         "track": [[0.0, 0.0], [10.0, 5.0]]}]})
    done = replan(s, plan, events, seed=0)
    wind = done.scenario.wind
    assert wind is not None and wind.by_round is not None
    assert [w.nominal.speed_mps for w in wind.by_round] == [0.0, 6.0, 6.0]
    assert check_plan(done.scenario, done.result.plan).ok  # rounds 2-3 hold in the new wind
    # the round flown keeps its still-air energy
    assert flight_stats(done.scenario, 0, done.result.plan.tours[0][0],
                        round_index=0).energy == pytest.approx(
        flight_stats(s, 0, plan.tours[0][0]).energy)
    bad = {"format": "earlybird.events/1", "after_round": 1, "events": [
        {"type": "wind", "wind": {"speed_mps": 6.0, "from_deg": 180.0, "by_round": [{}]}}]}
    with pytest.raises(InputError, match=r"events\[0\] \(wind\): wind.by_round: needs one wind "
                                         r"per round \(2\), got 1"):
        replan(s, plan, events_from_dict(bad), seed=0)


def test_a_leg_no_drone_can_fly_blocks_only_the_windows_that_hold_it():
    # 5 m/s from the east, airspeed at most 12 m/s at 8 m/s over the ground: a leg
    # heading (nearly) due east needs more. On the order [n1, east, n2, n3] the
    # leg n1 -> east cannot be flown; the windows after it can (prefix sums once
    # turned them all into nan: inf - inf).
    from earlybird.tours.candidates import window_energy

    targets = (Target("east", (500.0, 0.0)), *(Target(f"n{k}", (0.0, 200.0 * k))
                                              for k in (1, 2, 3)))
    s = Scenario(drones=(Drone("u1", (0.0, 0.0), 50_000.0, 8.0, max_airspeed_mps=12.0),),
                 targets=targets, rounds=1, wind=_wind(5.0, 90.0))
    positions = np.array([1, 0, 2, 3])
    start, end = np.array([0, 2, 0, 2]), np.array([1, 3, 0, 2])
    energy = window_energy(s, 0, positions, start, end)
    assert energy[0] == np.inf  # holds n1 -> east
    for k in (1, 2, 3):
        flight = list(positions[start[k]: end[k] + 1])
        assert energy[k] == pytest.approx(s.wind_costs.flight_energy(0, 0, flight).max())


def test_a_drone_the_wind_grounds_is_named_with_its_rounds(tmp_path, capsys):
    # 11 m/s in rounds 1-2 and 6 m/s in round 3: u1 (10 m/s at most) stays on the
    # ground while it blows, and every plan leaves it there; u2 flies throughout
    from earlybird.cli import main
    from earlybird.solvers import solve

    calm = generate_scenario("fig1", seed=1, targets=12, drones=2, rounds=3, battery=20_000.0)
    strong, light = RoundWind(WindVector(11.0, 90.0)), RoundWind(WindVector(6.0, 90.0))
    s = replace(calm, wind=Wind(strong, (strong, strong, light)), drones=(
        replace(calm.drones[0], max_airspeed_mps=10.0),
        replace(calm.drones[1], max_airspeed_mps=25.0)))
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario_to_dict(s)))
    assert main(["plan", str(path), "-a", "gap", "-o", str(tmp_path / "p.json")]) == 0
    out = capsys.readouterr().out
    assert "u1 cannot fly in rounds 1-2 (a wind above its max airspeed 10 m/s)" in out
    assert "u2 cannot" not in out
    for method in ("gap", "ils"):
        tours = solve(s, method, seed=0).plan.tours
        assert not any(tours[0][:2]) and check_plan(s, solve(s, method, seed=0).plan).ok


def test_a_forecast_error_adds_eight_members_and_a_flight_that_fits_them_fits_inside():
    # RoundWind.spread: eight members around the nominal wind, after the given
    # ensemble, on the octagon whose inscribed circle has the error's radius
    # (vertices 2 / cos 22.5 deg off). With the linear model a flight's energy
    # is convex in the wind, so a flight within its battery under them is
    # within it for every wind inside the octagon: every error up to 2 m/s,
    # whichever way, the worst directions (between two members) included.
    forecast = RoundWind(WindVector(6.0, 250.0), (WindVector(9.0, 230.0),))
    spread = forecast.spread(2.0)
    assert spread.ensemble[0] == WindVector(9.0, 230.0) and len(spread.ensemble) == 9
    off = spread.velocities[2:] - np.array(forecast.nominal.velocity)
    assert np.hypot(*off.T) == pytest.approx(np.full(8, 2.0 / math.cos(math.pi / 8)))
    assert forecast.spread(1.0, gust_mps=1.0) == spread  # a gust adds to the radius
    assert forecast.spread(0.0) is forecast
    with pytest.raises(ValueError, match="error_mps: must be a number >= 0"):
        forecast.spread(-1.0)
    with pytest.raises(ValueError, match="at most 64 members"):
        RoundWind(forecast.nominal, (forecast.nominal,) * 60).spread(1.0)
    with pytest.raises(ValueError, match="error_mps: at most 50 m/s"):
        forecast.spread(1e308)
    # a direction a hair west of north rounds to 360.0 in degrees % 360: it is 0
    assert WindVector.from_velocity(1e-17, -5.0) == WindVector(5.0, 0.0)
    rng = np.random.default_rng(3)
    s = generate_scenario("fig1", seed=3, targets=12, drones=1, rounds=1)
    for _ in range(20):
        flight = list(rng.permutation(12)[: rng.integers(2, 12)])
        worst = flight_stats(replace(s, wind=Wind(spread)), 0, flight).worst_energy
        for k in range(16):  # on the circle of the error, every 22.5 deg
            a = math.pi / 8 * k + rng.uniform(-0.05, 0.05)
            w = np.array(forecast.nominal.velocity) + 2.0 * np.array([math.sin(a), math.cos(a)])
            true = Wind(RoundWind(WindVector.from_velocity(*w)))
            assert flight_stats(replace(s, wind=true), 0, flight).energy <= worst + 1e-9


def test_generate_takes_the_forecast_error(tmp_path, capsys):
    from earlybird.cli import main

    out = tmp_path / "s.json"
    assert main(["generate", "--preset", "fig1", "--targets", "8", "--wind", "6,250",
                 "--wind-error-mps", "2", "-o", str(out)]) == 0
    assert "wind 6 m/s from 250 deg and 8 ensemble members" in capsys.readouterr().out
    assert len(json.loads(out.read_text())["wind"]["ensemble"]) == 8
    assert main(["generate", "--wind-error-mps", "2", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "wind_error_mps: 2 needs a nominal wind" in err


def _zigzag_home() -> Scenario:
    # A 9.5 m/s wind from the south (the air moves north) and an airspeed limit
    # of 16 m/s at 8 m/s over the ground: no leg may head within about 48 deg of
    # due south (8 + 9.5 > 16). t1 lies due north: its direct return cannot be
    # flown, but t1 -> t2 (south-east, airspeed 15.3) -> depot (south-west) can.
    # t3 is beyond the battery whichever way.
    targets = (Target("t1", (0.0, 500.0)), Target("t2", (400.0, 250.0)),
               Target("t3", (0.0, 9000.0)))
    wind = Wind(RoundWind(WindVector(9.5, 180.0)))
    return Scenario(drones=(Drone("u1", (0.0, 0.0), 3000.0, 8.0, max_airspeed_mps=16.0),),
                    targets=targets, rounds=2, wind=wind)


def test_a_target_only_a_zigzag_returns_from_is_reachable():
    s = _zigzag_home()
    costs = s.wind_costs
    assert not np.isfinite(costs.member_matrices(0)[0, 0, s.num_targets])  # t1 -> depot
    assert s.unreachable_targets.tolist() == [2]  # t1 is not called unreachable
    result = solve(s, "ils", seed=0)
    assert 0 in [t for f in result.plan.tours[0] for t in f]  # and a plan reaches it
    assert check_plan(s, result.plan).ok
    assert result.plan.extras["unreachable"] == ["t3"]


@pytest.mark.parametrize("seed", range(4))
def test_no_feasible_flight_visits_a_target_called_unreachable(seed):
    # every flight over up to 4 of 6 targets, under a strong wind with an
    # airspeed limit (legs against it cannot be flown): a target in a flight
    # that fits is never in unreachable_targets
    import itertools

    rng = np.random.default_rng(seed)
    targets = tuple(Target(f"t{k}", tuple(rng.uniform(-400, 400, 2))) for k in range(6))
    wind = Wind(RoundWind(WindVector(9.0, float(rng.uniform(0, 360))),
                          (WindVector(7.0, float(rng.uniform(0, 360))),)))
    s = Scenario(drones=(Drone("u1", (0.0, 0.0), float(rng.uniform(1500, 3000)), 8.0,
                               max_airspeed_mps=15.0),),
                 targets=targets, rounds=1, wind=wind)
    called = set(s.unreachable_targets.tolist())
    for k in range(1, 5):
        for flight in itertools.permutations(range(6), k):
            energy = s.wind_costs.flight_energy(0, 0, list(flight))
            if np.isfinite(energy).all() and energy.max() <= s.drones[0].battery:
                assert not called & set(flight), (flight, called)


def test_a_storm_in_one_round_grounds_that_round_only():
    # 21 m/s in round 1 (above the 20 m/s limit), calm in round 2: the scenario
    # loads, no flight is planned in round 1, and the checker refuses one there
    data = scenario_to_dict(_scenario(max_airspeed_mps=20.0))
    data["wind"] = {"speed_mps": 0.0, "from_deg": 0.0, "by_round": [
        {"speed_mps": 21.0, "from_deg": 90.0}, {"speed_mps": 0.0, "from_deg": 0.0}]}
    s = scenario_from_dict(data, "s.json")
    for method in ("ils", "gap"):
        result = solve(s, method, seed=0)
        assert not any(r[0] for r in result.plan.tours if r) and check_plan(s, result.plan).ok
        assert sum(len(f) for r in result.plan.tours for f in r) > 0
    moved = [[list(result.plan.tours[0][1]), []]] + [[[], []] for _ in s.drones[1:]]
    from earlybird.model.plan import Plan

    report = check_plan(s, Plan.from_tours(s, moved, "x"))
    assert Kind.WIND in report.kinds() or Kind.BATTERY in report.kinds()
