"""The independent checker finds every kind of violation and recomputes metrics."""

import copy

from hypothesis import given, settings
from hypothesis import strategies as st

from earlybird.check import check_plan
from earlybird.io.formats import plan_to_dict
from earlybird.solvers import solve
from tests.conftest import make_scenario, random_scenario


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
    (line,) = check_plan(s, data).violations
    assert "round 1: energy 34.1421 exceeds battery 30" in line


def test_battery_tolerance_is_relative_1e_9():
    s = make_scenario([(10, 0)], [(0, 0)], battery=20.0 * (1 - 5e-10))
    assert check_plan(s, {"tours": [{"drone": "u1", "rounds": [["t1"]]}]}).ok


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
    assert len(check_plan(s, data).violations) == 1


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
