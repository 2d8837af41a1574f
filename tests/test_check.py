"""The independent checker finds every kind of violation and recomputes metrics."""

import copy
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from earlybird.check import Kind, check_plan
from earlybird.io.formats import plan_to_dict
from earlybird.solvers import solve
from tests.conftest import make_scenario, random_scenario


def _flights_only(report):
    """The problems of a hand-written tours block (it has no metrics block)."""
    return [p.message for p in report.problems if p.kind is not Kind.MISSING_METRICS]


def _valid_plan(seed=0):
    s = random_scenario(seed, targets=12, drones=2)
    return s, plan_to_dict(solve(s).plan, s)


def test_a_solver_plan_passes():
    s, data = _valid_plan()
    report = check_plan(s, data)
    assert report.ok and report.metrics.to_dict() == data["metrics"]


def test_battery_exceeded_is_reported():
    s = make_scenario([(10, 0), (0, 10)], [(0, 0)], battery=30.0)
    data = {"tours": [{"drone": "u1", "rounds": [["t1", "t2"]]}]}
    (line,) = _flights_only(check_plan(s, data))
    assert "round 1: energy 34.1421 exceeds battery 30" in line


def test_battery_tolerance_is_relative_1e_9():
    s = make_scenario([(10, 0)], [(0, 0)], battery=20.0 * (1 - 5e-10))
    assert not _flights_only(check_plan(s, {"tours": [{"drone": "u1", "rounds": [["t1"]]}]}))


def test_every_structural_violation_is_listed():
    s = make_scenario([(1, 0), (2, 0)], [(0, 0), (3, 0)], rounds=2)
    data = {"tours": [
        {"drone": "u1", "rounds": [["t1"], ["t1", "tX"], []]},
        {"drone": "u9", "rounds": []},
        {"drone": "u1", "rounds": []},
    ]}
    v = check_plan(s, data).violations
    assert any("has 3 rounds, the scenario allows 2" in x for x in v)
    assert any("target 't1' already visited (drone 'u1' round 1)" in x for x in v)
    assert any("unknown target 'tX'" in x for x in v)
    assert any("unknown drone 'u9'" in x for x in v)
    assert any("more than one tours entry" in x for x in v)


def test_a_target_in_two_flights_of_one_round_is_a_violation():
    s = make_scenario([(1, 0)], [(0, 0), (2, 0)], rounds=1)
    data = {"tours": [{"drone": "u1", "rounds": [["t1"]]}, {"drone": "u2", "rounds": [["t1"]]}]}
    assert len(_flights_only(check_plan(s, data))) == 1


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(["weighted_coverage", "total_coverage", "accumulative_coverage",
                        "new_per_round", "avg_delay_rounds", "avg_delay_s",
                        "completion_round", "energy_total", "flight_time_s"]),
       st.integers(min_value=0, max_value=5))
def test_any_tampered_metric_is_a_mismatch(key, seed):
    s, data = _valid_plan(seed)
    bad = copy.deepcopy(data)
    value = bad["metrics"][key]
    bad["metrics"][key] = value + [1] if isinstance(value, list) else value * 1.01 + 1
    report = check_plan(s, bad)
    assert not report.violations
    assert [m.split(":")[0] for m in report.mismatches] == [f"metrics.{key}"]


def _plan_file(tmp_path, algorithm="gap", **scenario_kw):
    """A scenario and a valid plan file for it, through the CLI."""
    from earlybird.cli import main

    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--preset", "fig1", "--targets", "30", "--battery", "900", "--seed", "2",
          "-o", str(scn)])
    main(["plan", str(scn), "-a", algorithm, "-o", str(plan)])
    return scn, plan


@pytest.mark.parametrize("edit, kind", [
    (lambda d: d.update(status="optimal"), Kind.CLAIM),
    (lambda d: d.update(status="excellent"), Kind.CLAIM),
    (lambda d: d.update(unreachable=["t1"]), Kind.CLAIM),
    (lambda d: d.update(bound=1.0, gap=0.0), Kind.CLAIM),
    (lambda d: d.update(all_tours_bound=d["metrics"]["weighted_coverage"]), Kind.CLAIM),
    (lambda d: d.pop("metrics"), Kind.MISSING_METRICS),
    (lambda d: d["metrics"].pop("avg_delay_s"), Kind.METRIC),
    (lambda d: d["tours"].append(dict(d["tours"][0])), Kind.DUPLICATE_DRONE),
    (lambda d: d.update(scenario="another"), Kind.OTHER_SCENARIO),
])
def test_edited_plan_files_are_caught(tmp_path, edit, kind):
    from earlybird.io.formats import read_plan_dict, read_scenario

    scn, plan = _plan_file(tmp_path)
    s, data = read_scenario(scn), read_plan_dict(plan)
    assert check_plan(s, data).ok
    edit(data)
    assert kind in check_plan(s, data).kinds()


def test_a_true_bound_claim_passes(tmp_path):
    from earlybird.cli import main
    from earlybird.io.formats import read_plan_dict, read_scenario

    scn, plan = _plan_file(tmp_path)
    main(["plan", str(scn), "-a", "opt", "--bounds", "-o", str(plan)])
    data = read_plan_dict(plan)
    assert {"bound", "gap", "status", "all_tours_bound"} <= set(data)
    assert check_plan(read_scenario(scn), data).ok


@pytest.mark.parametrize("edit, code", [
    (lambda d: d.update(scenario="another"), 2),
    (lambda d: d["tours"].append(dict(d["tours"][0])), 1),
    (lambda d: d.pop("metrics"), 1),
])
def test_check_exit_codes_follow_the_kind(tmp_path, capsys, edit, code):
    from earlybird.cli import main

    scn, plan = _plan_file(tmp_path)
    data = json.loads(plan.read_text())
    edit(data)
    plan.write_text(json.dumps(data))
    assert main(["check", str(scn), str(plan)]) == code


@pytest.mark.parametrize("method", ["ils", "gap"])
def test_a_corrupted_wind_cache_of_a_solver_is_caught(method):
    """The checker shares no state with the scenario a solver filled in: with
    the solver's leg energies in wind cut to 60 %, the plan it makes flies
    over the batteries, and the checker (recomputing every leg under every
    member from the scenario alone) says so."""
    import numpy as np

    from earlybird.model.generate import generate_scenario

    s = generate_scenario("fig1", seed=2, targets=40, drones=2, rounds=3, wind=(6.0, 250.0),
                          wind_error_mps=2.0)
    costs = s.wind_costs
    for key in range(costs.num_keys):
        wrong = np.array(costs.member_matrices(key)) * 0.6
        wrong.setflags(write=False)
        costs._member_matrices[key] = wrong
    costs._matrices.clear()
    plan = solve(s, method, seed=0).plan
    report = check_plan(s, plan)
    assert Kind.BATTERY in report.kinds()
    assert Kind.METRIC in report.kinds()  # the plan's own energies came from the cache


def test_corrupted_leg_lengths_around_zones_of_a_solver_are_caught():
    """With the solver's legs around no-fly zones replaced by straight lines
    (through the zones), the checker computes each leg of the plan itself."""
    import numpy as np

    from tests.conftest import zoned_scenario

    s = zoned_scenario(0, targets=30, drones=2, rounds=2)
    legs = s.legs
    graph = list(legs._graph)
    straight = np.hypot(*(legs.points[:, None, :] - legs.points[None, :, :]).transpose(2, 0, 1))
    wrong = np.where(np.isfinite(graph[5]), straight, graph[5])
    assert (wrong < graph[5] - 1e-6).any()  # some leg bends around a zone
    wrong.setflags(write=False)
    graph[5] = wrong
    legs.__dict__["_graph"] = tuple(graph)
    plan = solve(s, "gap").plan
    report = check_plan(s, plan)
    assert not report.ok and Kind.METRIC in report.kinds()
    # and the checker's own leg lengths are the true ones
    from earlybird.check import referee
    from earlybird.model.distances import AirspaceLegs

    truth = AirspaceLegs(legs.points, s.airspace).matrix
    pairs = np.array([[a, b] for a in range(0, 32, 3) for b in range(1, 32, 4)])
    assert np.allclose(referee(s).legs.between(pairs[:, 0], pairs[:, 1]),
                       truth[pairs[:, 0], pairs[:, 1]], rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("method", ["ils", "gap"])
def test_a_wrong_terrain_view_of_a_solver_is_caught(method):
    """Over terrain the solvers plan on a flat view of the scenario (its legs
    carry the climbs). With that view's climbs left out (a terrain-blind
    solver), the flights planned on it fly over their batteries: the checker,
    which prices every flight over the ground itself, says so; and ``solve``
    never reports such a plan, because it measures every flight over the
    ground before reporting it (trimming what does not fit)."""
    from dataclasses import replace

    from earlybird.model.distances import FixedLegs
    from earlybird.model.plan import Plan
    from earlybird.solvers import SOLVERS
    from earlybird.solvers._view import planning_view
    from tests.model.test_terrain import _hilly

    s = _hilly(3, targets=40, battery=1800.0)
    view = planning_view(s)
    flat = replace(s, terrain=None)
    stops = range(s.legs.num_nodes)
    blind = FixedLegs(s.legs.points, flat.legs.rows(stops, stops))
    assert (blind.matrix < view.legs.matrix - 1e-6).any()  # the climbs were there
    view.__dict__["legs"] = blind
    for cached in ("reachable", "depot_distance_m", "distance_m"):
        view.__dict__.pop(cached, None)
    extra = {"iterations": 1000} if method == "ils" else {}
    tours = SOLVERS[method](view, seed=0, time_limit=20, **extra).plan.tours
    report = check_plan(s, Plan.from_tours(s, tours, "blind"))
    assert Kind.BATTERY in report.kinds()
    assert check_plan(s, solve(s, method, seed=0, time_limit=20, **extra).plan).ok
