"""Solvers, registered by name: ``solve(scenario, method=...)``.

Every solver has the signature
``solver(scenario, *, time_limit=None, seed=0, **params) -> Result``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from earlybird.plan import Result
from earlybird.scenario import Scenario
from earlybird.solvers.gap import greedy_selection, prune, solve_gap
from earlybird.solvers.params import PARAMS, solver_params, time_limit_ok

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
    **params: Any,
) -> Result:
    """Plan ``scenario`` with the solver registered as ``method``.

    Raises
    ------
    ValueError
        For an unknown method, listing the known ones.
    """
    if method not in SOLVERS:
        raise ValueError(f"unknown method {method!r} (known: {', '.join(sorted(SOLVERS))})")
    if method in PARAMS:  # names and values checked by the solver's parameter class
        solver_params(method, **{k: v for k, v in params.items()
                                 if k not in ("candidates", "flights", "budget")})
    time_limit_ok(time_limit)
    return SOLVERS[method](scenario, time_limit=time_limit, seed=seed, **params)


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
