"""Every registered solver: checked plan, reproducible, input untouched, honest objective."""

import copy

import pytest

from earlybird.check import check_plan
from earlybird.io.formats import plan_to_dict, scenario_to_dict
from earlybird.model.plan import Status
from earlybird.solvers import SOLVERS, solve
from tests.conftest import random_scenario

CASES = [
    dict(seed=0),
    dict(seed=1, weights="tc"),
    dict(seed=2, weights=(4.0, 4.0, 1.0), values=True, heterogeneous=True),
    dict(seed=3, drones=3, targets=25, heterogeneous=True),
]


@pytest.mark.parametrize("method", sorted(SOLVERS))
@pytest.mark.parametrize("case", CASES, ids=lambda c: str(c["seed"]))
def test_solver_conformance(method, case):
    """Checked plan, claims included; same seed, same plan (without a time
    limit: with one, a portfolio's plan depends on the machine's speed)."""
    s = random_scenario(**case)
    before = copy.deepcopy(scenario_to_dict(s))
    result = solve(s, method, seed=5)
    report = check_plan(s, plan_to_dict(result, s))  # the plan file, status and bound too
    assert report.ok, report.violations + report.mismatches
    assert result.objective == pytest.approx(report.metrics.weighted_coverage)
    # without a limit a run ends on its own: proven (with a bound at least its
    # objective) or a heuristic's plan, never a stop it was not asked for
    if result.status is Status.OPTIMAL:
        assert result.bound is not None and result.bound >= result.objective - 1e-6
    else:
        assert result.status is Status.FEASIBLE and method != "opt", result.status
    assert scenario_to_dict(s) == before
    again = solve(s, method, seed=5)
    assert plan_to_dict(again.plan, s)["tours"] == plan_to_dict(result.plan, s)["tours"]
    limited = solve(s, method, seed=5, time_limit=1.0)
    assert check_plan(s, plan_to_dict(limited, s)).ok
    assert limited.objective >= solve(s, "gap").objective - 1e-9 or method == "tctpa"


def test_unknown_method_lists_known_ones():
    with pytest.raises(ValueError, match="unknown method 'magic' \\(known: gap"):
        solve(random_scenario(0), "magic")


@pytest.mark.parametrize("method", sorted(SOLVERS))
@pytest.mark.parametrize("boundary", [False, True], ids=["zones", "zones+boundary"])
def test_solver_conformance_in_restricted_airspace(method, boundary):
    """Restricted airspace: a checked plan whose every flown polyline (corner
    points included) stays out of every zone's interior and inside the
    boundary (shapely), and that never visits the target inside a zone."""
    import shapely

    from tests.conftest import zoned_scenario

    s = zoned_scenario(4, boundary=boundary)
    result = solve(s, method, seed=5)
    report = check_plan(s, plan_to_dict(result, s))
    assert report.ok, report.violations + report.mismatches
    flown = {i for rounds in result.plan.tours for flight in rounds for i in flight}
    assert 0 not in flown  # inside the square
    assert result.objective > 0
    bends = 0
    for u, rounds in enumerate(result.plan.tours):
        for flight in rounds:
            if not flight:
                continue
            depot = s.depot_node(u)
            points = s.legs.polyline([depot, *flight, depot])
            bends += len(points) - len(flight) - 2
            line = shapely.LineString(points)
            for zone in s.airspace.no_fly:
                assert not shapely.relate_pattern(line, zone.geometry, "T********"), zone.id
            if boundary:
                assert shapely.covers(s.airspace.boundary_geometry, line)
    assert bends > 0  # the zones are in the way: straight flights would cross them
