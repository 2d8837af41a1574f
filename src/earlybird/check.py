"""The independent checker: feasibility and metrics from the tours alone.

It reads a plan at the level of ids, as any outside tool would, and trusts
nothing a solver reported: every flight's energy is recomputed with the
scenario's energy model and every metric with :mod:`earlybird.metrics`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from earlybird.io.formats import plan_to_dict
from earlybird.metrics import Metrics, compute_metrics, flight_stats
from earlybird.plan import Plan
from earlybird.scenario import Scenario

BATTERY_RTOL = 1e-9
"""A flight is feasible when energy <= battery * (1 + BATTERY_RTOL) (formats.md)."""
METRIC_RTOL = 1e-6


@dataclass(frozen=True)
class CheckReport:
    """Violations found, and the metrics recomputed from the tours."""

    violations: list[str] = field(default_factory=list)
    mismatches: list[str] = field(default_factory=list)
    """Reported metrics that differ from the recomputed ones."""
    metrics: Metrics | None = None

    @property
    def ok(self) -> bool:
        return not self.violations and not self.mismatches


def check_plan(scenario: Scenario, plan: Plan | Mapping[str, Any]) -> CheckReport:
    """Every violation of ``plan`` against ``scenario``, and its true metrics.

    Violations: an unknown or repeated drone, an unknown target, a target
    visited more than once in the whole plan, more than N rounds for a drone,
    a flight over its battery. Mismatches: a reported metric (``metrics``
    key) that differs from the recomputed value.
    """
    data = plan_to_dict(plan, scenario) if isinstance(plan, Plan) else plan
    violations: list[str] = []
    drone_index = {d.id: u for u, d in enumerate(scenario.drones)}
    target_index = {t.id: i for i, t in enumerate(scenario.targets)}
    tours: list[list[list[int]]] = [[] for _ in scenario.drones]
    first_seen: dict[str, str] = {}
    seen_drones: set[str] = set()
    for entry in data.get("tours", []):
        drone_id = entry.get("drone")
        if drone_id not in drone_index:
            violations.append(f"unknown drone {drone_id!r}")
            continue
        if drone_id in seen_drones:
            violations.append(f"drone {drone_id!r} has more than one tours entry")
            continue
        seen_drones.add(drone_id)
        u = drone_index[drone_id]
        rounds = entry.get("rounds", [])
        if len(rounds) > scenario.rounds:
            violations.append(
                f"drone {drone_id!r} has {len(rounds)} rounds, the scenario allows "
                f"{scenario.rounds}"
            )
        for k, flight in enumerate(rounds):
            where = f"drone {drone_id!r} round {k + 1}"
            known = []
            for tid in flight:
                if tid not in target_index:
                    violations.append(f"{where}: unknown target {tid!r}")
                    continue
                if tid in first_seen:
                    violations.append(
                        f"{where}: target {tid!r} already visited ({first_seen[tid]})"
                    )
                else:
                    first_seen[tid] = where
                known.append(target_index[tid])
            tours[u].append(known)
            if known:
                stats = flight_stats(scenario, u, known)
                battery = scenario.drones[u].battery
                if stats.energy > battery * (1 + BATTERY_RTOL):
                    violations.append(
                        f"{where}: energy {stats.energy:.6g} exceeds battery {battery:.6g}"
                    )
    metrics = compute_metrics(scenario, tours)
    mismatches = _compare(data.get("metrics"), metrics)
    return CheckReport(violations=violations, mismatches=mismatches, metrics=metrics)


def _compare(reported: Any, metrics: Metrics) -> list[str]:
    if not isinstance(reported, Mapping):
        return []
    out = []
    for key, true in metrics.to_dict().items():
        if key not in reported:
            continue
        value = reported[key]
        if isinstance(true, list):
            same = isinstance(value, list) and [*value] == true
        else:
            same = (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and math.isclose(value, float(true),  # type: ignore[arg-type]
                                 rel_tol=METRIC_RTOL, abs_tol=1e-6)
            )
        if not same:
            out.append(f"metrics.{key}: reported {value!r}, recomputed {true!r}")
    return out
