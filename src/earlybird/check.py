"""The independent checker: feasibility and metrics from the tours alone.

It reads a plan at the level of ids, as any outside tool would, and trusts
nothing a solver reported: every flight's energy is recomputed with the
scenario's energy model and every metric with :mod:`earlybird.model.metrics`,
on a copy of the scenario that shares no computed state with it
(:func:`referee`): no leg matrix, no wind energies, no reachability a solver
filled in. Its legs around no-fly zones are computed leg by leg
(:class:`~earlybird.model.distances.PairLegs`), its wind energies piece by
piece under each member, so a wrong cache in a solver's scenario is caught.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from earlybird.errors import short
from earlybird.io.formats import plan_to_dict
from earlybird.model.metrics import Metrics, compute_metrics, flight_stats
from earlybird.model.plan import OPTIMAL_GAP, Plan
from earlybird.model.scenario import Scenario
from earlybird.validate import is_finite_number

BATTERY_RTOL = 1e-9
"""A flight is feasible when energy <= battery * (1 + BATTERY_RTOL) (formats.md)."""
METRIC_RTOL = 1e-6
STATUSES = ("optimal", "feasible", "time_limit", "interrupted", "infeasible", "error")
"""The values of :class:`earlybird.model.plan.Status`, as plan files carry them."""


class Kind(enum.Enum):
    """What kind of problem the checker found."""

    UNKNOWN_ID = "unknown_id"
    """The plan names a drone or target the scenario does not have."""
    OTHER_SCENARIO = "other_scenario"
    """The plan says it answers a scenario of another name."""
    DUPLICATE_DRONE = "duplicate_drone"
    """Two ``tours`` entries for one drone."""
    REPEATED_TARGET = "repeated_target"
    """A target in more than one flight (a plan is pruned)."""
    TOO_MANY_ROUNDS = "too_many_rounds"
    """More flights for a drone than the scenario's rounds."""
    BATTERY = "battery"
    """A flight's energy exceeds its drone's battery."""
    MISSION = "mission"
    """A flight after the fixed rounds outside its drone's ``rounds_available``,
    or a target inspected before its ``release_round``."""
    AIRSPACE = "airspace"
    """A stop inside a no-fly zone or outside the boundary, a leg no path joins,
    or a path over ground the terrain gives no height."""
    WIND = "wind"
    """A leg that needs an airspeed above the drone's ``max_airspeed_mps``."""
    MISSING_METRICS = "missing_metrics"
    """A plan file without its ``metrics`` block."""
    METRIC = "metric"
    """A reported metric differs from the recomputed one."""
    CLAIM = "claim"
    """An optional key (status, bound, gap, unreachable...) that is false or malformed."""


@dataclass(frozen=True)
class Violation:
    """One problem of a plan: its kind and a one-line message."""

    kind: Kind
    message: str

    def __str__(self) -> str:
        return self.message




@dataclass(frozen=True)
class CheckReport:
    """Problems found, and the metrics recomputed from the tours."""

    problems: tuple[Violation, ...] = ()
    metrics: Metrics | None = None

    @property
    def violations(self) -> list[str]:
        """Messages of every problem but metric mismatches."""
        return [p.message for p in self.problems if p.kind is not Kind.METRIC]

    @property
    def mismatches(self) -> list[str]:
        """Reported metrics that differ from the recomputed ones."""
        return [p.message for p in self.problems if p.kind is Kind.METRIC]

    @property
    def ok(self) -> bool:
        return not self.problems

    def kinds(self) -> set[Kind]:
        return {p.kind for p in self.problems}

    @property
    def foreign(self) -> bool:
        """Whether the plan is not about this scenario (unknown ids, another name)."""
        return bool(self.kinds() & {Kind.UNKNOWN_ID, Kind.OTHER_SCENARIO})


def _off_ground(scenario: Scenario, drone: int, flight: list[int]) -> bool:
    """Whether the flight's path (depot to depot, as flown) leaves the known
    ground of the scenario's terrain (False without terrain)."""
    if scenario.terrain is None:
        return False
    depot = scenario.depot_node(drone)
    up, _ = scenario.terrain.climb(scenario.legs.polyline([depot, *flight, depot]))
    return not np.isfinite(up)


def referee(scenario: Scenario) -> Scenario:
    """``scenario``'s data in a new object with none of its computed state
    (cached leg lengths, wind energies, reachability, relaxations): what the
    checker recomputes everything on. Legs around zones are computed leg by
    leg when asked (:class:`~earlybird.model.distances.PairLegs`)."""
    import dataclasses

    from earlybird.model.distances import Legs, PairLegs

    fresh = object.__new__(Scenario)
    for f in dataclasses.fields(Scenario):
        object.__setattr__(fresh, f.name, getattr(scenario, f.name))
    points = np.vstack([fresh.target_xy, fresh.depot_xy]
                       + ([fresh.landing_xy] if fresh.has_landing else []))
    fresh.__dict__["legs"] = (Legs(points) if fresh.airspace is None
                              else PairLegs(points, fresh.airspace))
    return fresh


def check_plan(scenario: Scenario, plan: Plan | Mapping[str, Any],
               verify_bounds: bool = True) -> CheckReport:
    """Every problem of ``plan`` against ``scenario``, and its true metrics.

    Everything is recomputed on :func:`referee` ``(scenario)``: no leg,
    energy or reachability a solver computed is read. Violations, by
    :class:`Kind`: an unknown or repeated drone, an unknown target, a target
    visited more than once in the whole plan, more than N rounds for a drone,
    a flight over its battery (in wind: under any member of its round's
    forecast), a stop in a no-fly zone or outside the boundary or a leg no
    path joins (airspace), a leg needing an airspeed above the drone's limit
    (wind), a flight outside its drone's ``rounds_available`` or a target
    before its ``release_round`` (mission), a plan naming another scenario,
    a missing ``metrics`` block (plan files only), and any optional key the
    plan claims that is false: ``status`` not a known status, ``bound``
    below the plan's own W(N), ``gap`` not equal to (bound - W) / bound,
    ``unreachable`` not the targets no drone can reach, ``all_tours_bound``
    below its recomputed value (with ``verify_bounds``; an LP) or below W.
    Mismatches: a reported metric that differs from the recomputed value.

    Parameters
    ----------
    scenario
        The scenario the plan answers.
    plan
        A :class:`Plan`, or a plan file's dictionary (read at the level of
        ids, as an outside tool writes it).
    verify_bounds
        Recompute a claimed ``all_tours_bound`` (an LP) instead of checking
        it against W(N) only.

    Returns
    -------
    CheckReport
        The violations, the mismatches and the recomputed metrics;
        ``report.ok`` when there is none.
    """
    is_file = not isinstance(plan, Plan)
    data = plan_to_dict(plan, scenario) if isinstance(plan, Plan) else plan
    scenario = referee(scenario)  # nothing any solver computed: everything anew
    problems: list[Violation] = []

    def found(kind: Kind, message: str) -> None:
        problems.append(Violation(kind, message))

    named = data.get("scenario")
    if is_file and named not in (None, "") and scenario.name and named != scenario.name:
        found(Kind.OTHER_SCENARIO, f"the plan is for scenario {short(named)}, this scenario is "
                                   f"{short(scenario.name)}")
    drone_index = {d.id: u for u, d in enumerate(scenario.drones)}
    target_index = {t.id: i for i, t in enumerate(scenario.targets)}
    tours: list[list[list[int]]] = [[] for _ in scenario.drones]
    fixed = data.get("fixed_rounds", 0)
    if isinstance(fixed, bool) or not isinstance(fixed, int) or not 0 <= fixed <= scenario.rounds:
        found(Kind.CLAIM, f"fixed_rounds {short(fixed)} is not an integer in "
                          f"[0, {scenario.rounds}]")
        fixed = 0
    first_seen: dict[str, str] = {}
    seen_drones: set[str] = set()
    for entry in data.get("tours", []):
        drone_id = entry.get("drone")
        if drone_id not in drone_index:
            found(Kind.UNKNOWN_ID, f"unknown drone {short(drone_id)}")
            continue
        if drone_id in seen_drones:
            found(Kind.DUPLICATE_DRONE, f"drone {short(drone_id)} has more than one tours entry")
            continue
        seen_drones.add(drone_id)
        u = drone_index[drone_id]
        rounds = entry.get("rounds", [])
        if len(rounds) > scenario.rounds:
            found(Kind.TOO_MANY_ROUNDS, f"drone {short(drone_id)} has {len(rounds)} rounds, the "
                                        f"scenario allows {scenario.rounds}")
        for k, flight in enumerate(rounds):
            where = f"drone {short(drone_id)} round {k + 1}"
            known = []
            for tid in flight:
                if tid not in target_index:
                    found(Kind.UNKNOWN_ID, f"{where}: unknown target {short(tid)}")
                    continue
                if tid in first_seen:
                    found(Kind.REPEATED_TARGET,
                          f"{where}: target {short(tid)} already visited ({first_seen[tid]})")
                else:
                    first_seen[tid] = where
                known.append(target_index[tid])
            tours[u].append(known)
            if k < fixed:
                continue  # flown: a fact, counted in the metrics, never re-checked
            if known and not scenario.available[u, min(k, scenario.rounds - 1)]:
                window = scenario.drones[u].rounds_available
                found(Kind.MISSION, f"{where}: the drone flies outside its rounds_available "
                                    f"{list(window) if window else None}")
            for i in known:
                if scenario.release[i] > k + 1:
                    found(Kind.MISSION, f"{where}: target {short(scenario.targets[i].id)} is "
                                        f"released in round {scenario.release[i]} only")
            blocked = [i for i in known if i in scenario.blocked_targets]
            for i in blocked:
                zone = scenario.blocked_targets[i]
                found(Kind.AIRSPACE, f"{where}: target {short(scenario.targets[i].id)} lies "
                      + ("outside the boundary" if zone == "boundary"
                         else f"inside no-fly zone {short(zone)}"))
            if known and not blocked:
                stats = flight_stats(scenario, u, known, round_index=k)
                if not np.isfinite(stats.distance_m):
                    found(Kind.AIRSPACE, f"{where}: no path around the no-fly zones joins its "
                                         "stops")
                    continue
                battery = scenario.drones[u].battery
                if not np.isfinite(stats.worst_energy) and _off_ground(scenario, u, known):
                    found(Kind.AIRSPACE, f"{where}: its path passes where the terrain has no "
                                         "ground height (outside its grid, or next to a null "
                                         "sample)")
                elif not np.isfinite(stats.worst_energy):
                    found(Kind.WIND, f"{where}: a leg needs an airspeed above max_airspeed_mps "
                                     f"{scenario.drones[u].max_airspeed_mps:g} in "
                                     f"{_members(stats, lambda e: not np.isfinite(e))}")
                elif stats.worst_energy > battery * (1 + BATTERY_RTOL):
                    if len(stats.energy_members) > 1:
                        limit = battery * (1 + BATTERY_RTOL)
                        which = _members(stats, lambda e, cap=limit: e > cap)
                        found(Kind.BATTERY, f"{where}: energy {stats.worst_energy:.6g} exceeds "
                              f"battery {battery:.6g} in {which}")
                    else:
                        found(Kind.BATTERY, f"{where}: energy {stats.energy:.6g} exceeds "
                                            f"battery {battery:.6g}")
    metrics = compute_metrics(scenario, tours, fixed if isinstance(fixed, int) else 0)
    if is_file and "metrics" not in data:
        found(Kind.MISSING_METRICS, "no metrics block: a plan reports its metrics "
                                    "(formats.md); write it with earlybird")
    problems += [Violation(Kind.METRIC, m) for m in _compare(data.get("metrics"), metrics)]
    problems += [Violation(Kind.CLAIM, m)
                 for m in _claims(scenario, data, metrics, verify_bounds)]
    return CheckReport(problems=tuple(problems), metrics=metrics)


_number = is_finite_number


def _members(stats: Any, bad: Any) -> str:
    """Which wind members a check fails in: 'the nominal wind', 'ensemble member 2'..."""
    names = [("the nominal wind" if j == 0 else f"ensemble member {j}")
             for j, e in enumerate(stats.energy_members) if bad(e)]
    return ", ".join(names) if names else "the nominal wind"



def _claims(scenario: Scenario, data: Mapping[str, Any], metrics: Metrics,
            verify_bounds: bool) -> list[str]:
    """What is false among the optional keys a plan claims."""
    out = []
    w = metrics.weighted_coverage
    tol = METRIC_RTOL * max(1.0, abs(w))
    if "status" in data and data["status"] not in STATUSES:
        out.append(f"status: {short(data['status'])} is not a status "
                   f"(known: {', '.join(STATUSES)})")
    elif data.get("status") == "optimal" and not (
            _number(data.get("gap")) and _number(data.get("bound")) and (
                data["gap"] <= OPTIMAL_GAP
                or data["bound"] - w <= OPTIMAL_GAP * scenario.objective_scale)):
        out.append(f"status: 'optimal' needs a proof: a bound with gap <= {OPTIMAL_GAP:g}, got "
                   f"gap {short(data.get('gap'))}")
    if "bound" in data:
        bound = data["bound"]
        if not _number(bound) or bound < w - tol:
            out.append(f"bound: {short(bound)} is below the plan's own weighted coverage {w:.6g}")
        elif "gap" in data:
            gap = data["gap"]
            true = 0.0 if bound <= 0 else (bound - w) / bound
            if not _number(gap) or not math.isclose(gap, true, rel_tol=1e-6, abs_tol=1e-9):
                out.append(f"gap: reported {short(gap)}, (bound - W) / bound is {true:.6g}")
    elif "gap" in data:
        out.append("gap: reported without a bound")
    if "unreachable" in data:
        claimed = data["unreachable"]
        true_ids = [scenario.targets[i].id for i in scenario.unreachable_targets]
        if not isinstance(claimed, list) or sorted(map(str, claimed)) != sorted(true_ids):
            out.append(f"unreachable: reported {short(claimed)}, the targets no drone can reach "
                       f"and return from are {short(true_ids)}")
    if "dropped" in data and not (isinstance(data["dropped"], int)
                                  and not isinstance(data["dropped"], bool)
                                  and 0 <= data["dropped"] <= scenario.num_targets):
        out.append(f"dropped: expected a number of targets, got {short(data['dropped'])}")
    if "candidate_lp_bound" in data and not (_number(data["candidate_lp_bound"])
                                             and data["candidate_lp_bound"] >= 0):
        out.append(f"candidate_lp_bound: expected a number >= 0, got "
                   f"{short(data['candidate_lp_bound'])}")
    for key in ("route_bound", "tour_lp_bound"):  # verified for what they must be,
        if key in data:  # not recomputed (minutes)
            claimed = data[key]
            if not _number(claimed) or claimed < w - tol:
                out.append(f"{key}: {short(claimed)} is below the plan's own weighted "
                           f"coverage {w:.6g}")
    if "all_tours_bound" in data:
        claimed = data["all_tours_bound"]
        if not _number(claimed) or claimed < w - tol:
            out.append(f"all_tours_bound: {short(claimed)} is below the plan's own weighted "
                       f"coverage {w:.6g}")
        elif verify_bounds:
            from earlybird.bounds.all_tours import all_tours_bound

            try:
                recomputed = all_tours_bound(scenario)
            except ValueError:
                recomputed = None
            if recomputed is None:
                out.append("all_tours_bound: this scenario's energy model has no all-tours "
                           "bound")
            elif recomputed.converged and (  # (a dual value only bounds the LP: no verdict)
                    claimed < (true_bound := recomputed.value) * (1 - 1e-6) - 1e-6):
                out.append(f"all_tours_bound: reported {claimed:.6g}, recomputed "
                           f"{true_bound:.6g}")
    return out


def _compare(reported: Any, metrics: Metrics) -> list[str]:
    if not isinstance(reported, Mapping):
        return []
    out = []
    for key, true in metrics.to_dict().items():
        if key not in reported:
            out.append(f"metrics.{key}: missing, recomputed {short(true)}")
            continue
        value = reported[key]
        if isinstance(true, list):
            same = isinstance(value, list) and [*value] == true
        else:
            same = value == true or (is_finite_number(value) and math.isclose(
                value, float(true),  # type: ignore[arg-type]
                rel_tol=METRIC_RTOL, abs_tol=1e-6))
        if not same:
            out.append(f"metrics.{key}: reported {short(value)}, recomputed {short(true)}")
    return out
