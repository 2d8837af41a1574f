"""A plan (which drone flies which targets in which round) and solver results."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from earlybird.model.metrics import Metrics, compute_metrics
from earlybird.model.scenario import Scenario
from earlybird.status import Status

__all__ = ["OPTIMAL_GAP", "Plan", "PlanTours", "Result", "Status", "normalise_tours"]

PlanTours = tuple[tuple[tuple[int, ...], ...], ...]


def normalise_tours(scenario: Scenario, tours: Sequence[Sequence[Sequence[int]]]) -> PlanTours:
    """Tuples of ints, one entry per drone, trailing empty rounds dropped."""
    out = []
    for u in range(scenario.num_drones):
        rounds = [tuple(int(i) for i in flight) for flight in tours[u]] if u < len(tours) else []
        while rounds and not rounds[-1]:
            rounds.pop()
        out.append(tuple(rounds))
    return tuple(out)


@dataclass(frozen=True)
class Plan:
    """Flights by drone and round, as target indices, with their metrics.

    ``tours[u][k]`` is drone u's flight in round k+1 (empty: no flight).
    """

    tours: PlanTours
    algorithm: str
    metrics: Metrics
    runtime_s: Mapping[str, float] = field(default_factory=dict)
    extras: Mapping[str, Any] = field(default_factory=dict)
    """Optional plan keys beyond ``formats.md`` (status, bound, unreachable...)."""
    fixed_rounds: int = 0
    """k: rounds 1..k are what was flown (a mission in progress, formats.md)."""

    @classmethod
    def from_tours(
        cls,
        scenario: Scenario,
        tours: Sequence[Sequence[Sequence[int]]],
        algorithm: str,
        runtime_s: Mapping[str, float] | None = None,
        extras: Mapping[str, Any] | None = None,
        fixed_rounds: int = 0,
    ) -> Plan:
        normal = normalise_tours(scenario, tours)
        return cls(
            tours=normal,
            algorithm=algorithm,
            metrics=compute_metrics(scenario, normal, int(fixed_rounds)),
            runtime_s=dict(runtime_s or {}),
            extras=dict(extras or {}),
            fixed_rounds=int(fixed_rounds),
        )

    def flights(self) -> list[tuple[int, int, tuple[int, ...]]]:
        """(drone, round index from 0, flight) for every non-empty flight."""
        return [
            (u, k, flight)
            for u, rounds in enumerate(self.tours)
            for k, flight in enumerate(rounds)
            if flight
        ]


OPTIMAL_GAP = 1e-6
"""A plan is OPTIMAL when proven within this gap, relative to the plan or to
the objective's scale (:attr:`Scenario.objective_scale`, where solver
tolerances are absolute); the checker holds plan files to the same rule."""


@dataclass(frozen=True)
class Result:
    """What every solver returns: the plan and the facts of the run.

    The run's facts (status, bound, gap, other bounds) live here and only
    here; :meth:`plan_keys` gives them as the optional keys of a plan file.
    """

    plan: Plan
    objective: float
    """Weighted coverage W(N) of the plan under the scenario's weights."""
    status: Status
    solver: str
    params: Mapping[str, Any] = field(default_factory=dict)
    bound: float | None = None
    """An upper bound on the objective over the solver's search space, where
    the solver proves one (``opt``: over the candidate tours)."""
    bounds: Mapping[str, float] = field(default_factory=dict)
    """Other upper bounds computed for this plan, by name
    (``candidate_lp_bound``, ``all_tours_bound``; see :mod:`earlybird.bounds.all_tours`)."""

    @property
    def runtime_s(self) -> Mapping[str, float]:
        return self.plan.runtime_s

    @property
    def gap(self) -> float | None:
        """(bound - objective) / bound, 0 when the bound is 0; None without a bound."""
        if self.bound is None:
            return None
        return 0.0 if self.bound <= 0 else (self.bound - self.objective) / self.bound

    def plan_keys(self) -> dict[str, Any]:
        """The run's facts as optional plan-file keys (``status``, ``bound``, ``gap``,
        and each of :attr:`bounds`)."""
        keys: dict[str, Any] = {"status": self.status.value}
        if self.bound is not None:
            keys.update(bound=self.bound, gap=self.gap)
        keys.update(self.bounds)
        return keys
