"""A round's flight logs to the events ``replan`` needs (``earlybird events
--from-log``): ``earlybird.events/1``, formats.md.

For each log (one flight of one drone in round k):

- which drone: ``named`` (``--drone u1=log.ulg``), else the MAVLink system
  id k of a telemetry log is the scenario's k-th drone;
- where: a log with global positions is projected into the scenario's
  plane (its ``geo`` origin); otherwise its local frame (north, east from
  the take-off point) is placed at the drone's depot;
- ``flown``: the targets of the drone's planned flight that it really
  inspected, in the order flown: it came within ``inspect_radius`` metres
  and stayed there at least the target's ``hover_s``; with
  ``energy_used`` (the log's battery energy over the flight, in
  ``energy_units``) and ``track`` (the path, planar metres, about one point
  every 2 s);
- ``drone_lost``: the log ends farther than ``home_radius`` from the depot;
- ``battery``: the log states a battery capacity below the scenario's.

Drones without a log flew as planned (formats.md): no event.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError, short
from earlybird.io.flightlogs import FlightLog, read_log
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.operations.calibrate import UNITS

TRACK_STEP_S = 2.0
"""Seconds between the points of a ``track``."""


def events_from_logs(scenario: Scenario, plan: Plan, paths: Sequence[str], round_: int, *,
                     named: Mapping[str, str] | None = None, inspect_radius: float = 10.0,
                     home_radius: float = 25.0, energy_units: str = "Wh") -> dict[str, Any]:
    """The ``earlybird.events/1`` document of round ``round_`` (module docstring)."""
    if isinstance(round_, bool) or not 1 <= round_ <= scenario.rounds:
        raise InputError(f"--round: must be in [1, {scenario.rounds}], got {round_}")
    for name, value in (("--inspect-radius", inspect_radius), ("--home-radius", home_radius)):
        if not value > 0:
            raise InputError(f"{name}: must be > 0 m, got {value}")
    named = dict(named or {})
    ids = {d.id: u for u, d in enumerate(scenario.drones)}
    for path, drone_id in named.items():
        if drone_id not in ids:
            raise InputError(f"--drone: unknown drone {short(drone_id)} (for {path})")
    logs = [read_log(p, need_battery=False) for p in paths]
    owner: dict[int, FlightLog] = {}
    for path, log in zip(paths, logs, strict=True):
        if path in named:
            u = ids[named[path]]
        elif log.system_id is not None and 1 <= log.system_id <= scenario.num_drones:
            u = log.system_id - 1
        else:
            raise InputError(f"{path}: which drone flew it? (--drone ID={path}; its MAVLink "
                             f"system id {log.system_id} names no drone of the scenario)")
        if u in owner:
            raise InputError(f"{path}: drone {short(scenario.drones[u].id)} has two logs "
                             f"({owner[u].source} too)")
        owner[u] = log
    events: list[dict[str, Any]] = []
    scale = UNITS[energy_units]
    for u in sorted(owner):
        log, drone = owner[u], scenario.drones[u]
        xy = _planar(scenario, u, log)
        span = np.arange(len(log.t))  # the round's log is its flight
        planned = list(plan.tours[u][round_ - 1]) if round_ - 1 < len(plan.tours[u]) else []
        inspected = _inspected(scenario, planned, log.t[span], xy[span], inspect_radius)
        event: dict[str, Any] = {"type": "flown", "drone": drone.id, "round": round_,
                                 "inspected": [scenario.targets[i].id for i in inspected]}
        if log.power_w is not None or log.energy_wh is not None:
            used = log.used_wh
            event["energy_used"] = float(used[span][-1] - used[span][0]) * scale
        event["track"] = _track(log.t[span], xy[span])
        events.append(event)
        finite = np.flatnonzero(np.isfinite(xy[:, 0]))
        if len(finite):
            last = xy[finite[-1]]
            if float(np.hypot(*(last - np.asarray(drone.depot)))) > home_radius:
                events.append({"type": "drone_lost", "drone": drone.id})
                continue
        if log.battery_wh is not None and log.battery_wh * scale < drone.battery * (1 - 1e-9):
            events.append({"type": "battery", "drone": drone.id,
                           "battery": float(log.battery_wh * scale)})
    return {"format": "earlybird.events/1", "after_round": round_, "events": events}


def _planar(scenario: Scenario, u: int, log: FlightLog) -> NDArray[np.float64]:
    """The log's positions in the scenario's plane (module docstring)."""
    if log.lonlat is not None and scenario.geo_origin is not None:
        from earlybird.io.geo import _projection

        forward, _ = _projection(*scenario.geo_origin)
        x, y = forward.transform(log.lonlat[:, 0], log.lonlat[:, 1])
        return np.column_stack([x, y])
    if not np.isfinite(log.xy).any():
        raise InputError(f"{log.source}: the log has no position")
    start = log.xy[np.flatnonzero(np.isfinite(log.xy[:, 0]))[0]]
    return log.xy - start + np.asarray(scenario.drones[u].depot)


def _inspected(scenario: Scenario, planned: list[int], t: NDArray[np.float64],
               xy: NDArray[np.float64], radius: float) -> list[int]:
    """Planned targets the drone came within ``radius`` of for at least their
    hover_s (one sample period of slack), in the order it first did so."""
    if not planned or not len(t):
        return []
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    found: list[tuple[float, int]] = []
    for i in planned:
        near = np.hypot(*(xy - scenario.target_xy[i]).T) <= radius
        if not near.any():
            continue
        need = float(scenario.hover_s[i])
        edges = np.flatnonzero(np.diff(np.concatenate(([0], near.astype(int), [0]))))
        for lo, hi in zip(edges[::2], edges[1::2] - 1, strict=True):
            stayed = t[hi] - t[lo] + step
            if stayed >= need:
                done = t[lo] + need  # the moment its hover was complete
                found.append((float(done), i))
                break
    return [i for _, i in sorted(found)]


def _track(t: NDArray[np.float64], xy: NDArray[np.float64]) -> list[list[float]]:
    ok = np.isfinite(xy[:, 0])
    t, xy = t[ok], xy[ok]
    if not len(t):
        return []
    keep = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + TRACK_STEP_S, TRACK_STEP_S)))
    keep = keep[keep < len(t)]
    keep = np.union1d(keep, [len(t) - 1])
    return [[round(float(x), 2), round(float(y), 2)] for x, y in xy[keep]]
