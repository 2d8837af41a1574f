"""A round's flight logs to the events ``replan`` needs (``earlybird events
--from-log``): ``earlybird.events/1``, formats.md.

For each log (one flight of one drone in round k):

- which drone: ``named`` (``--drone u1=log.ulg``), else the MAVLink system
  id k of a telemetry log is the scenario's k-th drone;
- where: a log with global positions is projected into the scenario's
  plane (its ``geo`` origin); otherwise its local frame is placed with its
  home (the autopilot's HOME_POSITION, else its first position) at the
  drone's depot. A log that lies far outside the scenario
  (:data:`FAR_M` beyond its targets and depots) is refused: another place's
  log, or another scenario;
- ``flown``: the targets of the drone's planned flight that it really
  inspected, in the order flown: it came within ``inspect_radius`` metres
  and stayed there at least the target's ``hover_s``; with
  ``energy_used`` (the log's battery energy over the flight, in
  ``energy_units``) and ``track`` (the path, planar metres, about one point
  every 2 s);
- ``drone_lost``: the drone was in the air and the log ends farther than
  ``home_radius`` from the depot (a log that never left the ground is a
  drone that did not fly: nothing inspected, not lost);
- ``battery``: the log states a battery capacity below the scenario's, in
  ``energy_units`` (needed unless the energy model says its units: a linear
  model's are the user's own);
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
from earlybird.io.flightlogs import FlightLog, distinct_logs, read_log
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.model.wind import RoundWind, Wind, WindVector
from earlybird.operations.calibrate import UNITS
from earlybird.validate import is_finite_number

TRACK_STEP_S = 2.0
"""Seconds between the points of a ``track``."""

MIN_WIND_S = 10.0
"""Seconds of airborne wind estimates a measured wind needs (a ground test or
a hop measures nothing)."""

MAX_RADIUS_M = 10_000.0
"""The largest inspect or home radius (metres): a larger one makes every
planned target inspected and no drone lost."""

FAR_M = 50_000.0
"""A log whose positions lie farther than this outside the scenario's
targets and depots is refused."""


@dataclass(frozen=True)
class RoundLogs:
    """What :func:`round_events` made of a round's logs."""

    events: dict[str, Any]
    """The ``earlybird.events/1`` document."""
    measured: MeasuredWind | None
    """What the logs measured of the wind (None where they measured none)."""
    notes: list[str]
    """What a user should know (missing samples, a flight that inspected
    nothing, fields left out for want of units), one line each."""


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
    """The mean wind the logs estimated while in the air, or None when they
    hold less than :data:`MIN_WIND_S` of airborne estimates (or only zeros)."""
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
    if weight.sum() < MIN_WIND_S or not np.any(wind != 0):
        return None  # a ground test, a hop, or an estimator that never ran (exact zeros)
    mean = (wind * weight[:, None]).sum(axis=0) / weight.sum()
    off = np.hypot(*(wind - mean).T)
    order = np.argsort(off)
    cumulative = np.cumsum(weight[order]) / weight.sum()
    p90 = float(off[order][min(np.searchsorted(cumulative, 0.9), len(off) - 1)])
    return MeasuredWind(WindVector.from_velocity(float(mean[0]), float(mean[1])), p90,
                        float(weight.sum()))


def round_events(scenario: Scenario, plan: Plan, paths: Sequence[str], round_: int, *,
                 named: Mapping[str, str] | None = None, inspect_radius: float = 10.0,
                 home_radius: float = 25.0, energy_units: str | None = None,
                 wind: bool = False, wind_error_mps: float = 0.0) -> RoundLogs:
    """The ``earlybird.events/1`` document of round ``round_`` (module docstring),
    what its logs measured of the wind, and notes.

    ``energy_units`` (Wh, J or kJ): the scenario's energy units, for
    ``energy_used`` and ``battery``; None takes them from the energy model
    where it has physical ones (rotary-wing: Wh) and otherwise leaves those
    out, with a note (a linear model's units are whatever its costs were
    written in)."""
    if isinstance(round_, bool) or not 1 <= round_ <= scenario.rounds:
        raise InputError(f"round: must be in [1, {scenario.rounds}], got {round_}")
    for name, value in (("inspect_radius", inspect_radius), ("home_radius", home_radius)):
        if not is_finite_number(value) or not 0 < value <= MAX_RADIUS_M:
            raise InputError(f"{name}: must be a number in (0, {MAX_RADIUS_M:g}] m, got "
                             f"{short(value)}")
    if energy_units is None and scenario.energy.name == "rotary-wing":
        energy_units = "Wh"
    if energy_units is not None and energy_units not in UNITS:
        raise InputError(f"energy_units: one of {', '.join(UNITS)}, got {short(energy_units)}")
    named = dict(named or {})
    ids = {d.id: u for u, d in enumerate(scenario.drones)}
    for path, drone_id in named.items():
        if drone_id not in ids:
            raise InputError(f"drone: unknown drone {short(drone_id)} (for {path})")
    logs = [read_log(p, need_battery=False) for p in paths]
    distinct_logs(logs)
    notes = [f"{log.source}: {note}" for log in logs for note in log.notes]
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
    scale = None if energy_units is None else UNITS[energy_units]
    unitless = False
    for u in sorted(owner):
        log, drone = owner[u], scenario.drones[u]
        xy = _planar(scenario, u, log)
        _check_owner(scenario, u, log, xy, home_radius)
        span = np.arange(len(log.t))  # the round's log is its flight
        planned = list(plan.tours[u][round_ - 1]) if round_ - 1 < len(plan.tours[u]) else []
        inspected = _inspected(scenario, planned, log.t[span], xy[span], inspect_radius)
        event: dict[str, Any] = {"type": "flown", "drone": drone.id, "round": round_,
                                 "inspected": [scenario.targets[i].id for i in inspected]}
        airborne = float(np.sum(np.gradient(log.t)[log.in_air])) if len(log.t) > 1 else 0.0
        if log.power_w is not None or log.energy_wh is not None:
            if scale is None:
                unitless = True
            else:
                used = log.used_wh
                event["energy_used"] = float(used[span][-1] - used[span][0]) * scale
        event["track"] = _track(log.t[span], xy[span])
        events.append(event)
        if not log.in_air.any():
            notes.append(f"{log.source}: drone {short(drone.id)} never left the ground in "
                         "this log: it inspected nothing (not lost)")
            continue
        if planned and not inspected and airborne >= MIN_WIND_S:
            notes.append(f"{log.source}: drone {short(drone.id)} flew {airborne / 60:.1f} min "
                         f"and came within {inspect_radius:g} m of none of its "
                         f"{len(planned)} planned targets: its own log? (--drone ID=LOG)")
        finite = np.flatnonzero(np.isfinite(xy[:, 0]))
        if len(finite):
            last = xy[finite[-1]]
            if float(np.hypot(*(last - np.asarray(drone.depot)))) > home_radius:
                events.append({"type": "drone_lost", "drone": drone.id})
                continue
        if log.battery_wh is not None:
            if scale is None:
                unitless = True
            elif log.battery_wh * scale < drone.battery * (1 - 1e-9):
                events.append({"type": "battery", "drone": drone.id,
                               "battery": float(log.battery_wh * scale)})
    if unitless:
        notes.append("energy_used and battery left out: the scenario's linear energy model "
                     "does not say its units (--energy-units Wh, J or kJ if its costs are "
                     "in those)")
    measured = measured_wind(logs)
    if wind:
        events.append(_wind_event(scenario, round_, measured, wind_error_mps))
    return RoundLogs({"format": "earlybird.events/1", "after_round": round_,
                      "events": events}, measured, notes)


def _check_owner(scenario: Scenario, u: int, log: FlightLog, xy: NDArray[np.float64],
                 home_radius: float) -> None:
    """Refuse a log that lies far from the scenario, or (placed by its global
    positions) that takes off at another drone's depot."""
    finite = np.isfinite(xy).all(axis=1)
    if not finite.any():
        return
    points = np.vstack([scenario.target_xy, scenario.depot_xy])
    lo, hi = points.min(axis=0), points.max(axis=0)
    off = np.maximum(np.maximum(lo - xy[finite], xy[finite] - hi), 0.0)
    far = float(np.hypot(off[:, 0], off[:, 1]).max())
    if far > FAR_M:
        raise InputError(f"{log.source}: its positions lie {far / 1000:,.0f} km outside the "
                         "scenario's targets and depots: another place's log, or a scenario "
                         "made for another place?")
    if log.lonlat is None or scenario.geo_origin is None or not log.in_air.any():
        return
    start = xy[np.flatnonzero(finite)[0]]
    depots = scenario.depot_xy
    gaps = np.hypot(*(depots - start).T)
    if gaps[u] > home_radius and gaps.min() <= home_radius:
        other = scenario.drones[int(np.argmin(gaps))].id
        raise InputError(f"{log.source}: it takes off {gaps.min():.0f} m from drone "
                         f"{short(other)}'s depot and {gaps[u]:.0f} m from drone "
                         f"{short(scenario.drones[u].id)}'s: the logs swapped? (--drone "
                         "ID=LOG)")


def _wind_event(scenario: Scenario, round_: int, measured: MeasuredWind | None,
                error_mps: float) -> dict[str, Any]:
    """The measured wind as the forecast of rounds round_+1..N."""
    if round_ >= scenario.rounds:
        raise InputError(f"wind: round {round_} is the last: no round is left "
                         "to plan in the measured wind")
    if measured is None:
        raise InputError(f"wind: the logs hold less than {MIN_WIND_S:g} s of wind "
                         "estimates in the air (PX4 wind_estimate, MAVLink WIND, ArduPilot "
                         "XKF2; a ground test measures none): no wind event")
    try:
        forecast = RoundWind(measured.wind).spread(error_mps)
    except ValueError as exc:
        raise InputError(f"wind_error_mps: {exc}") from None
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
    return log.xy - home_of(log) + np.asarray(scenario.drones[u].depot)


def home_of(log: FlightLog) -> NDArray[np.float64]:
    """Where the log's drone took off, in its local frame: the autopilot's
    home position (the local frame's origin is the estimator's, which need
    not be home: a log may start in the air), else its first position."""
    if log.home_xy is not None and np.isfinite(log.home_xy).all():
        return np.asarray(log.home_xy, dtype=float)
    return log.xy[np.flatnonzero(np.isfinite(log.xy[:, 0]))[0]]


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
