"""Solvers, registered by name: ``solve(scenario, method=...)``.

Every solver has the signature
``solver(scenario, *, time_limit=None, seed=0, **params) -> Result``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from earlybird.model.plan import Result, Status
from earlybird.model.scenario import Scenario
from earlybird.solvers.gap import greedy_selection, prune, solve_gap
from earlybird.solvers.params import PARAMS, seed_ok, solver_params, time_limit_ok

Solver = Callable[..., Result]


# The other solvers import their heavy dependencies (HiGHS, numba, scipy's
# optimisers) only when they are called.
def solve_ils(scenario: Scenario, **kwargs: Any) -> Result:
    """See :func:`earlybird.solvers.ils.solve_ils`."""
    from earlybird.solvers.ils import solve_ils as run

    return run(scenario, **kwargs)


def solve_opt(scenario: Scenario, **kwargs: Any) -> Result:
    """See :func:`earlybird.solvers.opt.solve_opt`."""
    from earlybird.solvers.opt import solve_opt as run

    return run(scenario, **kwargs)


def solve_tctpa(scenario: Scenario, **kwargs: Any) -> Result:
    """See :func:`earlybird.solvers.tctpa.solve_tctpa`."""
    from earlybird.solvers.tctpa import solve_tctpa as run

    return run(scenario, **kwargs)


SOLVERS: dict[str, Solver] = {
    "ils": solve_ils,
    "gap": solve_gap,
    "opt": solve_opt,
    "tctpa": solve_tctpa,
}
"""Registered solvers by method name."""


def solve(
    scenario: Scenario,
    method: str = "gap",
    *,
    time_limit: float | None = None,
    seed: int = 0,
    history: Any = None,
    fixed_rounds: int = 0,
    **params: Any,
) -> Result:
    """Plan ``scenario`` with the solver registered as ``method``.

    Parameters
    ----------
    scenario
        What to plan.
    method
        A name in :data:`SOLVERS`: ``ils``, ``gap``, ``opt`` or ``tctpa``.
    time_limit
        Seconds for the whole run, preparation included (None: no limit).
        A run stopped by it returns its best plan with status
        ``time_limit``; Ctrl-C likewise, with status ``interrupted``.
    seed
        The random seed: same seed, same plan (without a time limit).
    history
        A mission in progress: ``history[u]`` holds drone u's first
        ``fixed_rounds`` flights as flown. They stay as they are, and the
        solver plans rounds ``fixed_rounds + 1 .. N``
        (:mod:`earlybird.model.mission`).
    fixed_rounds
        How many rounds ``history`` holds.
    **params
        The solver's own parameters, checked by its parameter class
        (:mod:`earlybird.solvers.params`; ``iterations``, ``restarts``...
        for ``ils``). Also ``warm`` (``ils`` only): full-scenario tours of
        the rounds to plan, ``warm[u][0]`` being round ``fixed_rounds + 1``,
        where the search starts.

    Returns
    -------
    Result
        The plan, its weighted coverage, the status and the run's facts
        (bounds where the solver proves one).

    Raises
    ------
    ValueError
        For an unknown method (listing the known ones), an unknown or bad
        parameter, or a bad time limit.
    """
    if method not in SOLVERS:
        raise ValueError(f"unknown method {method!r} (known: {', '.join(sorted(SOLVERS))})")
    if method in PARAMS:  # names and values checked by the solver's parameter class
        solver_params(method, **{k: v for k, v in params.items()
                                 if k not in ("candidates", "flights", "budget", "warm")})
    time_limit_ok(time_limit)
    seed = seed_ok(seed)
    if "warm" in params and method != "ils":
        raise ValueError(f"warm: only ils starts from given tours, not {method}")
    if not fixed_rounds and params.get("warm") is None:
        params.pop("warm", None)
        return _run(method, scenario, time_limit, seed, params)
    return _solve_future(scenario, method, time_limit, seed, history or [], fixed_rounds,
                         params)


def _solve_future(scenario: Scenario, method: str, time_limit: float | None, seed: int,
                  history: Any, fixed_rounds: int, params: dict[str, Any]) -> Result:
    """Rounds k+1..N after the k flown (:func:`earlybird.model.mission.future_problem`)."""
    import time

    from earlybird.model.metrics import compute_metrics
    from earlybird.model.mission import future_problem
    from earlybird.solvers._result import solver_result

    started = time.perf_counter()
    future = future_problem(scenario, history, fixed_rounds)
    flown = compute_metrics(scenario, [list(h) for h in future.history],
                            fixed_rounds).weighted_coverage
    if future.scenario is None:  # nothing left to plan: the facts are the plan
        return solver_result(
            scenario, future.join([]), solver=method, status=Status.OPTIMAL,
            runtime_s={"total": time.perf_counter() - started}, bound=flown,
            fixed_rounds=fixed_rounds)
    if params.get("warm") is not None:
        params["warm"] = future.to_future(params["warm"])
    if time_limit is not None:
        time_limit = max(time_limit - (time.perf_counter() - started), 0.01)
    from earlybird.stopping import progress_offset

    with progress_offset(flown):  # live progress in W(N) of the whole mission
        sub = _run(method, future.scenario, time_limit, seed, params)
    tours = future.join(sub.plan.tours)
    runtime = {**sub.runtime_s, "total": time.perf_counter() - started}
    return solver_result(
        scenario, tours, solver=sub.solver, status=sub.status, runtime_s=runtime,
        params=sub.params, bound=None if sub.bound is None else sub.bound + flown,
        algorithm=f"{scenario.weights_label}-{sub.solver}",
        extras={k: v for k, v in sub.plan.extras.items() if k != "unreachable"},
        fixed_rounds=fixed_rounds)


def _run(method: str, scenario: Scenario, time_limit: float | None, seed: int,
         params: dict[str, Any]) -> Result:
    """``method`` on ``scenario`` after :func:`_prepared`; over terrain or with
    landing points on its planning view
    (:func:`earlybird.solvers._view.planning_view`), the plan then
    reported on ``scenario`` itself (trimmed against the exact energy where
    the view's legs, which have no triangle inequality over terrain, let a
    skipped target make a flight heavier)."""
    import time

    from earlybird.solvers._result import solver_result
    from earlybird.solvers._view import planning_view
    from earlybird.stopping import preparing

    started = time.perf_counter()
    if scenario.terrain is None and (not scenario.has_landing or method == "ils"):
        # (ils flies to landing points itself: its kernels end each route there)
        return SOLVERS[method](scenario, time_limit=_prepared(scenario, time_limit),
                               seed=seed, **params)
    with preparing(time_limit):
        view = planning_view(scenario)
    view_s = time.perf_counter() - started
    if time_limit is not None:
        time_limit = max(time_limit - (time.perf_counter() - started), 0.01)
    sub = SOLVERS[method](view, time_limit=_prepared(view, time_limit), seed=seed, **params)
    out = solver_result(
        scenario, sub.plan.tours, solver=sub.solver, status=sub.status,
        runtime_s={("terrain" if scenario.terrain is not None else "view"): view_s,
                   **sub.runtime_s,
                   "total": time.perf_counter() - started},
        params=sub.params, bound=sub.bound, algorithm=sub.plan.algorithm,
        extras={k: v for k, v in sub.plan.extras.items() if k != "unreachable"})
    import dataclasses

    out = dataclasses.replace(out, bounds=sub.bounds)
    if out.status is Status.OPTIMAL and out.objective < sub.objective * (1 - 1e-9):
        out = dataclasses.replace(out, status=Status.FEASIBLE)  # (trimmed: not proven)
    return out


def _prepared(scenario: Scenario, time_limit: float | None) -> float | None:
    """:func:`earlybird.model.scenario.prepare` (what every solver needs
    first, stoppable), and the time left for the solver."""
    from earlybird.model.scenario import prepare

    spent = prepare(scenario, time_limit)
    return None if time_limit is None else max(time_limit - spent, 0.01)


__all__ = [
    "SOLVERS",
    "Solver",
    "greedy_selection",
    "prune",
    "solve",
    "solve_gap",
    "solve_ils",
    "solve_opt",
    "solve_tctpa",
]
