"""Replanning between rounds: events in, a new scenario and plan out.

``earlybird replan SCENARIO PLAN EVENTS`` (``earlybird.events/1``,
formats.md) after round k: the events say what really happened (flights
flown differently, drones lost or added, batteries changed, targets added
or cancelled); :func:`apply_events` turns them into the updated scenario
(``rounds_available``, ``release_round``, new and removed entries), the k
rounds flown (facts) and what is left of the old plan's future flights;
:func:`replan` plans rounds k+1..N from there (the default solver starts
from what is left of the old plan, so a replan is never worse than that
plan repaired) and reports what changed in each drone's next flight.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from typing import Any

from earlybird.errors import InputError, short
from earlybird.io.wind import wind_from_dict
from earlybird.model.metrics import compute_metrics
from earlybird.model.plan import Plan, Result, Status
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.wind import Wind
from earlybird.operations.planning import with_reserve
from earlybird.validate import is_finite_number

EVENTS_FORMAT = "earlybird.events/1"
EVENT_TYPES = ("flown", "drone_lost", "drone_added", "battery", "wind", "targets_added",
               "targets_cancelled")


@dataclass(frozen=True)
class Events:
    """An ``earlybird.events/1`` document, checked for shape."""

    after_round: int
    events: tuple[Any, ...]
    source: str = "<events>"


def read_events(path: str | os.PathLike[str]) -> Events:
    """An events file (``earlybird.events/1``, ``formats.md``) at ``path``, checked."""
    from earlybird.io.inputs import load_json

    return events_from_dict(load_json(path), str(path))


def events_from_dict(data: Any, source: str = "<events>") -> Events:
    """An events document, checked: one-line :class:`InputError` naming
    ``source``, the field and the bad value.
    """
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected an object, got {short(data)}")
    if data.get("format") != EVENTS_FORMAT:
        raise InputError(f"{source}: format: expected {EVENTS_FORMAT!r}, got "
                         f"{short(data.get('format'))}")
    k = data.get("after_round")
    if isinstance(k, bool) or not isinstance(k, int):
        raise InputError(f"{source}: after_round: expected an integer, got {short(k)}")
    events = data.get("events", [])
    if not isinstance(events, list):
        raise InputError(f"{source}: events: expected a list, got {short(events)}")
    for j, event in enumerate(events):
        if not isinstance(event, dict) or event.get("type") not in EVENT_TYPES:
            kind = event.get("type") if isinstance(event, dict) else event
            raise InputError(f"{source}: events[{j}]: type must be one of "
                             f"{', '.join(EVENT_TYPES)}, got {short(kind)}")
    return Events(after_round=k, events=tuple(events), source=source)


@dataclass
class Applied:
    """What the events make of a scenario and plan (module docstring)."""

    scenario: Scenario
    fixed_rounds: int
    history: list[list[list[int]]]
    """history[u]: drone u's k flights as flown (indices of the new scenario)."""
    warm: list[list[list[int]]]
    """What is left of the old plan's rounds k+1..N (new indices): lost drones
    and inspected or cancelled targets out; ``warm[u][0]`` is round k+1."""
    old_next: dict[str, list[str]] = field(default_factory=dict)
    """Each drone's round k+1 flight in the old plan (target ids)."""


def apply_events(scenario: Scenario, plan: Plan, events: Events,
                 allow_unplanned: bool = False) -> Applied:
    """The updated scenario, the flown rounds and what is left of ``plan``.

    Raises
    ------
    InputError
        One line naming the events file, the event (index and type) and the
        bad value. ``scenario`` and ``plan`` are never modified.
    """
    src, n_rounds, k = events.source, scenario.rounds, events.after_round

    def fail(j: int | None, message: str) -> InputError:
        if j is None:
            return InputError(f"{src}: {message}")
        return InputError(f"{src}: events[{j}] ({events.events[j]['type']}): {message}")

    if not 1 <= k <= n_rounds:
        raise fail(None, f"after_round: must be in [1, {n_rounds}], got {k}")
    if k == n_rounds:
        raise fail(None, f"after_round: {k} is the mission's last round: nothing is left "
                         "to replan (earlybird check verifies the plan as flown)")
    if plan.fixed_rounds > k:
        raise fail(None, f"after_round {k}: the plan has {plan.fixed_rounds} rounds flown "
                         "already (fixed_rounds); events come after them")
    drone_ids = {d.id: u for u, d in enumerate(scenario.drones)}
    target_ids = {t.id: i for i, t in enumerate(scenario.targets)}
    # the k rounds as flown: the plan's, unless a flown event says otherwise
    history = [[list(r) for r in list(plan.tours[u])[:k]] for u in range(scenario.num_drones)]
    for rounds in history:
        rounds += [[] for _ in range(k - len(rounds))]
    drones = list(scenario.drones)
    added_drones: list[Drone] = []
    added_targets: list[Target] = []
    cancelled: set[int] = set()
    lost: set[int] = set()
    reported: set[tuple[int, int]] = set()
    wind = scenario.wind
    forecast_given = False
    for j, event in enumerate(events.events):
        kind = event["type"]
        if kind in ("flown", "drone_lost", "battery"):
            drone_id = event.get("drone")
            if drone_id not in drone_ids:
                raise fail(j, f"unknown drone {short(drone_id)}")
            u = drone_ids[drone_id]
            available = scenario.drones[u].rounds_available
            if kind != "flown" and available is not None and available[1] <= k:
                raise fail(j, f"drone {short(drone_id)} flies no more after round "
                              f"{available[1]} (lost or out of service already)")
            if kind == "battery" and u in lost:
                raise fail(j, f"drone {short(drone_id)} is lost (an earlier event): it has "
                              "no battery to change")
        if kind == "flown":
            n = event.get("round")
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= k:
                raise fail(j, f"round: must be an integer in [1, {k}] (after_round), got "
                              f"{short(n)}")
            if n <= plan.fixed_rounds:
                raise fail(j, f"round {n} is already recorded as flown in the plan "
                              f"(fixed_rounds {plan.fixed_rounds})")
            if (u, n) in reported:
                raise fail(j, f"drone {short(drone_id)} round {n} is reported twice")
            reported.add((u, n))
            inspected = event.get("inspected")
            if not isinstance(inspected, list):
                raise fail(j, f"inspected: expected a list of target ids, got "
                              f"{short(inspected)}")
            planned = set(plan.tours[u][n - 1]) if n - 1 < len(plan.tours[u]) else set()
            flight = []
            for tid in inspected:
                if tid not in target_ids:
                    raise fail(j, f"unknown target {short(tid)}")
                i = target_ids[tid]
                if i not in planned and not allow_unplanned:
                    raise fail(j, f"target {short(tid)} was not planned in drone "
                                  f"{short(drone_id)}'s round {n} flight (--allow-unplanned "
                                  "accepts it)")
                flight.append(i)
            history[u][n - 1] = flight
            for key in ("energy_used",):
                if key in event and (not is_finite_number(event[key]) or event[key] < 0):
                    raise fail(j, f"{key}: must be a finite number >= 0, got "
                                  f"{short(event[key])}")
            if "track" in event:
                track = event["track"]
                if not isinstance(track, list) or not all(
                        isinstance(p, list) and len(p) == 2 and all(
                            is_finite_number(c) for c in p) for p in track):
                    raise fail(j, "track: expected [[x, y], ...] (planar metres), got "
                                  f"{short(track)}")
        elif kind == "wind":
            if forecast_given:
                raise fail(j, "a second wind event (one forecast per replan)")
            forecast_given = True
            data = event.get("wind")
            try:
                if not isinstance(data, dict):
                    raise ValueError(f"wind: expected an object, got {short(data)}")
                forecast = wind_from_dict(data, n_rounds - k)
            except ValueError as exc:
                raise fail(j, str(exc)) from None
            wind = (wind or Wind()).with_rounds_from(k, forecast, n_rounds)
        elif kind == "drone_lost":
            if u in lost:
                raise fail(j, f"drone {short(drone_id)} is reported lost twice")
            lost.add(u)
        elif kind == "battery":
            battery = event.get("battery")
            if not is_finite_number(battery) or battery <= 0:
                raise fail(j, f"battery: must be a finite number > 0, got {short(battery)}")
            drones[u] = replace(drones[u], battery=float(battery))
        elif kind == "drone_added":
            spec: Any = event.get("drone")
            if not isinstance(spec, dict):
                raise fail(j, f"drone: expected an object, got {short(spec)}")
            if spec.get("id") in drone_ids or spec.get("id") in {d.id for d in added_drones}:
                raise fail(j, f"drone id {short(spec.get('id'))} exists already")
            try:
                get: Any = spec.get  # the Drone checks every value
                added_drones.append(Drone(
                    id=get("id"), depot=tuple(get("depot", ())),
                    battery=get("battery"), speed_mps=get("speed_mps"),
                    rounds_available=(k + 1, n_rounds) if k < n_rounds else (k + 1, k),
                    max_airspeed_mps=get("max_airspeed_mps")))
            except (ValueError, TypeError) as exc:
                raise fail(j, str(exc)) from None
        elif kind == "targets_added":
            items = event.get("targets")
            if not isinstance(items, list):
                raise fail(j, f"targets: expected a list, got {short(items)}")
            item: Any
            for item in items:
                if not isinstance(item, dict):
                    raise fail(j, f"targets: expected objects, got {short(item)}")
                if item.get("id") in target_ids or item.get("id") in {
                        t.id for t in added_targets}:
                    raise fail(j, f"target id {short(item.get('id'))} exists already")
                if k >= n_rounds:
                    raise fail(j, "no round is left to inspect new targets in")
                try:
                    field_of: Any = item.get  # the Target checks every value
                    added_targets.append(Target(
                        id=field_of("id"), xy=tuple(field_of("xy", ())),
                        hover_s=item.get("hover_s", 0.0), value=item.get("value", 1.0),
                        release_round=k + 1))
                except (ValueError, TypeError) as exc:
                    raise fail(j, str(exc)) from None
        else:  # targets_cancelled
            ids = event.get("ids")
            if not isinstance(ids, list):
                raise fail(j, f"ids: expected a list of target ids, got {short(ids)}")
            for tid in ids:
                if tid not in target_ids:
                    raise fail(j, f"unknown target {short(tid)}")
                if target_ids[tid] in cancelled:
                    raise fail(j, f"target {short(tid)} is cancelled twice")
                cancelled.add(target_ids[tid])
    # each target inspected at most once over the flown rounds
    first: dict[int, tuple[int, int]] = {}
    for u, rounds in enumerate(history):
        for n, flight in enumerate(rounds):
            for i in flight:
                if i in first:
                    a, m = first[i]
                    raise fail(None, f"target {short(scenario.targets[i].id)} inspected twice: "
                                     f"drone {short(scenario.drones[a].id)} round {m + 1} and "
                                     f"drone {short(scenario.drones[u].id)} round {n + 1}")
                first[i] = (u, n)
    for u in lost:
        first_round, last_round = drones[u].rounds_available or (1, n_rounds)
        drones[u] = replace(drones[u], rounds_available=(first_round,
                                                         max(first_round - 1, min(last_round, k))))
    # targets: cancelled ones leave unless already inspected (the record stays)
    keep = [i for i in range(scenario.num_targets) if i not in cancelled or i in first]
    index = {old: new for new, old in enumerate(keep)}
    try:
        new_scenario = replace(scenario, drones=tuple(drones) + tuple(added_drones),
                               targets=tuple(scenario.targets[i] for i in keep)
                               + tuple(added_targets), wind=wind)
    except ValueError as exc:  # the drones against the new forecast
        raise fail(None, str(exc)) from None
    new_history = [[[index[i] for i in flight] for flight in rounds] for rounds in history]
    new_history += [[[] for _ in range(k)] for _ in added_drones]
    warm: list[list[list[int]]] = []
    old_next: dict[str, list[str]] = {}
    for u in range(scenario.num_drones):
        future = list(plan.tours[u])[k:] if u not in lost else []
        warm.append([[index[i] for i in flight if i not in first and i not in cancelled]
                     for flight in future])
        nxt = plan.tours[u][k] if k < len(plan.tours[u]) else ()
        old_next[scenario.drones[u].id] = [scenario.targets[i].id for i in nxt]
    warm += [[] for _ in added_drones]
    return Applied(scenario=new_scenario, fixed_rounds=k, history=new_history, warm=warm,
                   old_next=old_next)


def default_stability_penalty(scenario: Scenario, fixed_rounds: int) -> float:
    """Half a target of mean value inspected in the next round, per target a
    change adds to or removes from a drone's next flight."""
    k = min(fixed_rounds, scenario.rounds - 1)
    return 0.5 * float(scenario.round_weights[k]) * float(scenario.values.mean())


@dataclass(frozen=True)
class Replanned:
    """What :func:`replan` returns: the scenario of the rounds left, the new
    plan, and how well the old plan would have done repaired.
    """

    scenario: Scenario
    result: Result
    repaired_objective: float
    """W(N) of the old plan repaired (its flown rounds and what is left of the rest)."""
    changes: dict[str, tuple[list[str], list[str]]]
    """For each drone id: (targets added to, removed from) its next flight."""
    kept_next: bool = False
    """With ``stable``: the next flights were kept (the change did not gain enough)."""


def replan(scenario: Scenario, plan: Plan, events: Events, *, method: str = "ils",
           time_limit: float | None = None, seed: int = 0, stable: float | None = None,
           reserve: float = 0.0, allow_unplanned: bool = False) -> Replanned:
    """Apply ``events`` and plan rounds k+1..N (module docstring).

    ``stable`` (a penalty in W(N) units per target added to or removed from a
    drone's next flight; :func:`default_stability_penalty` is a sensible
    value): the plan that keeps every next flight as it was (repaired) and
    replans the rounds after it wins unless the free replan gains more than
    the penalty of its changes. ``reserve``: plan every flight to use at
    most (1 - reserve) of its battery.

    Parameters
    ----------
    scenario, plan
        The mission and the plan it was flying.
    events
        What happened in the rounds flown (``earlybird.events/1``).
    method, time_limit, seed
        As :func:`earlybird.solvers.solve`.
    stable
        The penalty per target moved in or out of a drone's next flight
        (None: the free replan).
    reserve
        The share of every battery kept unused, in [0, 1).
    allow_unplanned
        Accept a target inspected in a flight the plan did not put it in.

    Returns
    -------
    Replanned
        The scenario of the rounds left, the new plan and the old one repaired.
    """
    from earlybird.model.mission import future_problem
    from earlybird.solvers import solve
    from earlybird.solvers._result import solver_result
    from earlybird.solvers.ils import repair

    applied = apply_events(scenario, plan, events, allow_unplanned)
    new, k = applied.scenario, applied.fixed_rounds
    planning = with_reserve(new, reserve)
    future = future_problem(planning, applied.history, k)
    kept = (repair(future.scenario, future.to_future(applied.warm))
            if future.scenario is not None else [])
    repaired_tours = future.join(kept)
    repaired = compute_metrics(new, repaired_tours, k).weighted_coverage
    params: dict[str, Any] = {"warm": applied.warm} if method == "ils" else {}
    result = solve(planning, method, time_limit=time_limit, seed=seed,
                   history=applied.history, fixed_rounds=k, **params)
    tours = [list(map(list, r)) for r in result.plan.tours]
    status, bound = result.status, result.bound
    if result.objective < repaired - 1e-9:  # never worse than the old plan, repaired
        tours, status, bound = repaired_tours, Status.FEASIBLE, None
    kept_next = False
    if stable is not None and k < new.rounds:
        if stable < 0 or not is_finite_number(stable):
            raise ValueError(f"stable: the penalty must be >= 0, got {short(stable)}")
        # the repaired old plan's rounds 1..k+1 as facts, the rest planned again
        fixed_next = [(list(r) + [[]])[: k + 1] for r in repaired_tours]
        steady = solve(planning, method, time_limit=time_limit, seed=seed,
                       history=fixed_next, fixed_rounds=k + 1)
        changed = sum(len(a) + len(b) for a, b in _changes(new, applied, tours).values())
        w_free = compute_metrics(new, tours, k).weighted_coverage
        if w_free - stable * changed <= steady.objective + 1e-9:
            tours = [list(map(list, r)) for r in steady.plan.tours]
            # optimal with the next flights kept is not optimal for the replan
            status = Status.FEASIBLE if steady.status is Status.OPTIMAL else steady.status
            bound, kept_next = None, True
    if reserve and status is Status.OPTIMAL:  # optimal for the reduced batteries only
        status, bound = Status.FEASIBLE, None
    if status is Status.OPTIMAL and bound is None:  # no proof to carry: not claimed
        status = Status.FEASIBLE
    final = solver_result(new, tours, solver=result.solver, status=status, bound=bound,
                          runtime_s=result.runtime_s, params=result.params,
                          algorithm=result.plan.algorithm, fixed_rounds=k,
                          extras={"reserve": reserve} if reserve else None)
    return Replanned(scenario=new, result=final, repaired_objective=repaired,
                     changes=_changes(new, applied, tours), kept_next=kept_next)


def _changes(scenario: Scenario, applied: Applied, tours: Any
             ) -> dict[str, tuple[list[str], list[str]]]:
    k = applied.fixed_rounds
    out = {}
    for u, drone in enumerate(scenario.drones):
        new_next = [scenario.targets[i].id for i in (tours[u][k] if k < len(tours[u]) else [])]
        old_next = applied.old_next.get(drone.id, [])
        added = [t for t in new_next if t not in set(old_next)]
        removed = [t for t in old_next if t not in set(new_next)]
        out[drone.id] = (added, removed)
    return out


def changes_text(replanned: Replanned, fixed_rounds: int) -> str:
    """What changed, as lines for the terminal."""
    lines = [f"next flights (round {fixed_rounds + 1}):"]
    for drone_id, (added, removed) in replanned.changes.items():
        if not added and not removed:
            lines.append(f"  {drone_id:<12} unchanged")
            continue
        parts = []
        if added:
            parts.append(f"+{len(added)} ({', '.join(added[:6])}"
                         f"{', ...' if len(added) > 6 else ''})")
        if removed:
            parts.append(f"-{len(removed)} ({', '.join(removed[:6])}"
                         f"{', ...' if len(removed) > 6 else ''})")
        lines.append(f"  {drone_id:<12} " + " ".join(parts))
    w = replanned.result.objective
    lines.append(f"W(N) {w:.6g}, the old plan repaired {replanned.repaired_objective:.6g} "
                 f"({w - replanned.repaired_objective:+.6g})"
                 + ("; next flights kept (--stable)" if replanned.kept_next else ""))
    return "\n".join(lines)
