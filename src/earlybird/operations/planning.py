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


def prepare(scenario: Scenario, time_limit: float | None = None) -> float:
    """Compute what every solver needs before its first plan and what cannot
    stop midway with anything to show: the leg lengths around no-fly zones,
    the leg energies in wind, the reachable targets. Ctrl-C and
    ``time_limit`` stop it (:class:`earlybird.stopping.Stopped`, saying how
    far it got) instead of running to its end. Returns the seconds it took."""
    import time

    from earlybird.stopping import part, preparing

    started = time.perf_counter()
    legs = 0.0 if not scenario.legs.restricted else 0.6 if scenario.windy else 0.95
    wind = 0.95 if scenario.windy else legs
    with preparing(time_limit):
        if scenario.legs.restricted:
            with part(0.0, legs):
                scenario.legs.kernel_matrix()
        if scenario.windy:
            costs = scenario.wind_costs
            step = (wind - legs) / max(1, costs.num_keys)
            for key in range(costs.num_keys):
                with part(legs + key * step, legs + (key + 1) * step):
                    costs.matrix(key)
        with part(wind, 1.0):
            _ = scenario.reachable
    return time.perf_counter() - started


def plan_mission(scenario: Scenario, method: str = "ils", *, time_limit: float | None = None,
                 seed: int = 0, reserve: float = 0.0, **params: Any) -> Result:
    """What ``earlybird plan`` runs (the web planner too): ``method`` on the
    batteries cut by ``reserve``, the result checked against the real ones
    and never reported optimal for them (``plan.extras['reserve']``)."""
    from earlybird.solvers import solve
    from earlybird.solvers._result import solver_result

    planning = with_reserve(scenario, reserve)
    spent = prepare(planning, time_limit)
    if time_limit is not None:
        time_limit = max(time_limit - spent, 0.01)
    result = solve(planning, method, time_limit=time_limit, seed=seed, **params)
    if planning is scenario:
        return result
    # optimal for the reduced batteries is not optimal for the real ones
    status = Status.FEASIBLE if result.status is Status.OPTIMAL else result.status
    return solver_result(scenario, result.plan.tours, solver=result.solver, status=status,
                         runtime_s=result.runtime_s, params=result.params,
                         algorithm=result.plan.algorithm, extras={"reserve": reserve})
