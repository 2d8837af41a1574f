"""Plans and results: tours normalised, the run's facts in one place."""

from earlybird.io.formats import plan_to_dict
from earlybird.model.plan import Plan, Result, Status, normalise_tours
from earlybird.solvers import solve
from tests.conftest import random_scenario


def test_tours_are_normalised_per_drone_with_trailing_empty_rounds_dropped():
    s = random_scenario(1, targets=6, drones=2)
    assert normalise_tours(s, [[[0, 1], [], []]]) == (((0, 1),), ())


def test_result_gap_and_plan_keys():
    s = random_scenario(1, targets=6, drones=2)
    plan = Plan.from_tours(s, [[[0, 1]]], "test")
    w = plan.metrics.weighted_coverage
    result = Result(plan=plan, objective=w, status=Status.TIME_LIMIT, solver="x",
                    bound=2 * w, bounds={"all_tours_bound": 3 * w})
    assert result.gap == 0.5
    assert result.plan_keys() == {"status": "time_limit", "bound": 2 * w, "gap": 0.5,
                                  "all_tours_bound": 3 * w}
    assert Result(plan=plan, objective=w, status=Status.FEASIBLE, solver="x").gap is None


def test_run_facts_are_not_copied_into_the_plan():
    s = random_scenario(2, targets=10, drones=2)
    result = solve(s, "opt")
    assert "status" not in result.plan.extras and "bound" not in result.plan.extras
    data = plan_to_dict(result, s)
    assert data["status"] == result.status.value and data["bound"] == result.bound
