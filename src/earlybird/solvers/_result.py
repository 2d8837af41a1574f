"""The one way every solver turns its tours into a :class:`Result`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from earlybird.model.plan import Plan, Result, Status
from earlybird.model.scenario import Scenario


def solver_result(scenario: Scenario, tours: Sequence[Sequence[Sequence[int]]], *,
                  solver: str, status: Status, runtime_s: Mapping[str, float],
                  params: Mapping[str, Any] | None = None, bound: float | None = None,
                  algorithm: str | None = None, extras: Mapping[str, Any] | None = None,
                  fixed_rounds: int = 0) -> Result:
    """A :class:`Result` of ``tours`` (target indices, ``tours[u][k]`` = drone u's
    flight in round k+1), with its metrics and the unreachable targets.

    The structure is verified here (indices in range, at most N rounds, each
    target at most once: a solver bug otherwise, raised as RuntimeError);
    feasibility and metrics are the independent checker's
    (:func:`earlybird.check.check_plan`), never the solver's word.
    """
    seen = np.zeros(scenario.num_targets, dtype=bool)
    for u, rounds in enumerate(tours):
        if any(len(f) for f in rounds[scenario.rounds:]):
            raise RuntimeError(f"{solver}: drone {u} flies after round {scenario.rounds}")
        for k, flight in enumerate(rounds):
            idx = np.asarray(flight, dtype=np.intp)
            if len(idx) and (idx.min() < 0 or idx.max() >= scenario.num_targets):
                raise RuntimeError(f"{solver}: a target index out of range in {list(flight)}")
            if len(idx) and k >= fixed_rounds and (
                    not scenario.available[u, k] or (scenario.release[idx] > k + 1).any()):
                raise RuntimeError(f"{solver}: drone {u} round {k + 1} breaks its "
                                   "rounds_available or a target's release_round")
            if seen[idx].any() or len(np.unique(idx)) != len(idx):
                raise RuntimeError(f"{solver}: a target in two flights ({list(flight)})")
            seen[idx] = True
    if scenario.windy or scenario.terrain is not None or scenario.has_landing:
        tours = _fit_exactly(scenario, tours, fixed_rounds)
    keys: dict[str, Any] = dict(extras or {})
    unreachable = scenario.unreachable_targets
    if len(unreachable):
        keys["unreachable"] = [scenario.targets[i].id for i in unreachable]
    plan = Plan.from_tours(scenario, tours, algorithm or f"{scenario.weights_label}-{solver}",
                           runtime_s=runtime_s, extras=keys, fixed_rounds=fixed_rounds)
    return Result(plan=plan, objective=plan.metrics.weighted_coverage, status=status,
                  solver=solver, params=dict(params or {}), bound=bound)


def _fit_exactly(scenario: Scenario, tours: Sequence[Sequence[Sequence[int]]],
                 fixed_rounds: int) -> list[list[list[int]]]:
    """In wind, targets dropped from the end of any planned flight that the
    exact evaluation (every member of its round's forecast) finds over its
    battery (over terrain and to landing points too). Solvers plan
    conservatively, so this only
    acts where removing a target made a flight heavier (no triangle
    inequality: airspace with wind, a power curve that is not convex, a
    detour that climbs less than the straight leg) or on round-off."""
    from earlybird.model.metrics import flight_stats

    out = []
    for u, rounds in enumerate(tours):
        battery = scenario.drones[u].battery
        kept = []
        for k, flight in enumerate(rounds):
            flight = list(flight)
            while flight and k >= fixed_rounds:
                stats = flight_stats(scenario, u, flight, round_index=k)
                if np.isfinite(stats.distance_m) and stats.worst_energy <= battery:
                    break
                flight.pop()
            kept.append(flight)
        out.append(kept)
    return out
