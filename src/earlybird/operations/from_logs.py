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
- ``battery``: the log states a battery capacity below the scenario's;
- ``wind`` (only when asked, ``wind=True``): the wind the logs measured in
  the air during the round (their estimates, time-weighted over every
  log), as the forecast of the rounds left, with ``wind_error_mps`` more
  members around it (:meth:`RoundWind.spread`). The measured wind of the
  last round is the persistence forecast: better than an old forecast when
  the wind has changed, and :func:`measured_wind` says how steady it was.

Drones without a log flew as planned (formats.md): no event.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError, short
from earlybird.io.flightlogs import FlightLog, read_log
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.model.wind import RoundWind, Wind, WindVector
from earlybird.operations.calibrate import UNITS

TRACK_STEP_S = 2.0
"""Seconds between the points of a ``track``."""


@dataclass(frozen=True)
class MeasuredWind:
    """What a round's logs measured of the wind."""

    wind: WindVector
    """The time-weighted mean of the logs' estimates in the air."""
    p90_mps: float
    """90 % of the samples were within this of the mean (the round's gusts and
    changes: a hint for ``wind_error_mps``)."""
    seconds: float
    """Seconds of estimates in the air it was drawn from."""

    def text(self) -> str:
        return (f"the logs measured {self.wind.speed_mps:.1f} m/s from "
                f"{self.wind.from_deg:.0f} deg over {self.seconds / 60:.1f} min in the air "
                f"(90 % of the estimates within {self.p90_mps:.1f} m/s of it)")


def measured_wind(logs: Sequence[FlightLog]) -> MeasuredWind | None:
    """The mean wind the logs estimated while in the air, or None when none did."""
    samples, weights = [], []
    for log in logs:
        if log.wind is None or len(log.t) < 2:
            continue
        dt = np.gradient(log.t)
        ok = log.in_air & np.isfinite(log.wind).all(axis=1)
        samples.append(log.wind[ok])
        weights.append(dt[ok])
    if not samples or not sum(len(w) for w in weights) or not sum(w.sum() for w in weights):
        return None
    wind, weight = np.vstack(samples), np.concatenate(weights)
    mean = (wind * weight[:, None]).sum(axis=0) / weight.sum()
    off = np.hypot(*(wind - mean).T)
    order = np.argsort(off)
    cumulative = np.cumsum(weight[order]) / weight.sum()
    p90 = float(off[order][min(np.searchsorted(cumulative, 0.9), len(off) - 1)])
    return MeasuredWind(WindVector.from_velocity(float(mean[0]), float(mean[1])), p90,
                        float(weight.sum()))


def round_events(scenario: Scenario, plan: Plan, paths: Sequence[str], round_: int, *,
                 named: Mapping[str, str] | None = None, inspect_radius: float = 10.0,
                 home_radius: float = 25.0, energy_units: str = "Wh", wind: bool = False,
                 wind_error_mps: float = 0.0) -> tuple[dict[str, Any], MeasuredWind | None]:
    """The ``earlybird.events/1`` document of round ``round_`` (module docstring)
    and what its logs measured of the wind (None where none estimates it)."""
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
    measured = measured_wind(logs)
    if wind:
        events.append(_wind_event(scenario, round_, measured, wind_error_mps))
    return {"format": "earlybird.events/1", "after_round": round_, "events": events}, measured


def _wind_event(scenario: Scenario, round_: int, measured: MeasuredWind | None,
                error_mps: float) -> dict[str, Any]:
    """The measured wind as the forecast of rounds round_+1..N."""
    if round_ >= scenario.rounds:
        raise InputError(f"--wind-from-logs: round {round_} is the last: no round is left "
                         "to plan in the measured wind")
    if measured is None:
        raise InputError("--wind-from-logs: no log estimates the wind in the air (PX4 "
                         "wind_estimate, MAVLink WIND, ArduPilot XKF2)")
    try:
        forecast = RoundWind(measured.wind).spread(error_mps)
    except ValueError as exc:
        raise InputError(f"--wind-error-mps: {exc}") from None
    return {"type": "wind", "wind": Wind(forecast).to_dict()}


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
