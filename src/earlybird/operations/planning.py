"""Planning a mission: a solver on batteries cut by a reserve, checked
against the real ones (what ``earlybird plan`` and the web planner run).

Replanning a mission in progress (:mod:`earlybird.operations.replan`)
plans its rounds left through the same :func:`plan_mission`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from earlybird.errors import short
from earlybird.model.plan import Result, Status
from earlybird.model.scenario import Scenario
from earlybird.validate import is_finite_number

__all__ = ["plan_mission", "prepare", "with_reserve"]

from earlybird.model.scenario import prepare  # noqa: E402 - (where it was)


def with_reserve(scenario: Scenario, reserve: float) -> Scenario:
    """The scenario with every battery cut to (1 - reserve) of itself, to plan on."""
    if not (is_finite_number(reserve) and 0.0 <= reserve < 1.0):
        raise ValueError(f"reserve: must be in [0, 1), got {short(reserve)}")
    if reserve == 0:
        return scenario
    cut = replace(scenario, drones=tuple(replace(d, battery=d.battery * (1.0 - reserve))
                                         for d in scenario.drones))
    if "legs" in scenario.__dict__:  # leg lengths do not depend on batteries: not twice
        cut.__dict__["legs"] = scenario.legs
    return cut


def plan_mission(scenario: Scenario, method: str = "ils", *, time_limit: float | None = None,
                 seed: int = 0, reserve: float = 0.0, **params: Any) -> Result:
    """What ``earlybird plan`` runs (the web planner too): ``method`` on the
    batteries cut by ``reserve``, the result checked against the real ones
    and never reported optimal for them (``plan.extras['reserve']``).

    Parameters
    ----------
    scenario
        What to plan.
    method, time_limit, seed, **params
        As :func:`earlybird.solvers.solve`.
    reserve
        The share of every battery kept unused, in [0, 1): each flight is
        planned to use at most (1 - reserve) of it.

    Returns
    -------
    Result
        As :func:`~earlybird.solvers.solve`, for the real batteries.
    """
    from earlybird.solvers import solve
    from earlybird.solvers._result import solver_result

    planning = with_reserve(scenario, reserve)
    result = solve(planning, method, time_limit=time_limit, seed=seed, **params)
    if planning is scenario:
        return result
    # optimal for the reduced batteries is not optimal for the real ones
    status = Status.FEASIBLE if result.status is Status.OPTIMAL else result.status
    return solver_result(scenario, result.plan.tours, solver=result.solver, status=status,
                         runtime_s=result.runtime_s, params=result.params,
                         algorithm=result.plan.algorithm, extras={"reserve": reserve})
