"""Missions for ground stations: QGroundControl plans, QGC WPL, GeoJSON, KML.

Coordinates go back to lon/lat through the scenario's projection (see
:mod:`earlybird.io.geo`). Altitudes are relative to the take-off point, or
over terrain (:attr:`Scenario.terrain`) above mean sea level at the ground +
``agl_m``, with waypoints wherever the line between two would leave the
tolerance around that height (:func:`terrain_profile`); or, on request, in
the terrain frame, for autopilots that follow the ground themselves.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from earlybird.colours import DRONE_COLOURS, UNINSPECTED, kml_colour
from earlybird.io.files import atomic_write, check_output_folder, inside, safe_names
from earlybird.io.geo import to_lonlat
from earlybird.model.areas import shading
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.model.timeline import flight_times

EXPORT_FORMATS = ("qgc", "wpl", "geojson", "kml")

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LAND = 21
MAV_CMD_DO_CHANGE_SPEED = 178
SPEED_TYPE_GROUND = 1.0
MAV_CMD_IMAGE_START_CAPTURE = 2000
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
TERRAIN_FRAMES = ("amsl", "terrain")
"""How missions over terrain give heights: above mean sea level (MAV_FRAME_GLOBAL,
with waypoints along the ground) or above the terrain (MAV_FRAME_GLOBAL_TERRAIN_ALT)."""
DEFAULT_TERRAIN_TOLERANCE_M = 5.0
"""How far a mission over terrain may leave ``agl_m`` between two waypoints (AMSL)."""
QGC_ALTITUDE_MODE = {MAV_FRAME_GLOBAL_RELATIVE_ALT: 1, MAV_FRAME_GLOBAL: 2,
                     MAV_FRAME_GLOBAL_TERRAIN_ALT: 4}
"""QGroundControl's AltitudeMode of each frame (relative, AMSL, terrain frame)."""
KML_NS = "http://www.opengis.net/kml/2.2"
"""The namespace of KML 2.2 documents."""
FIRMWARE = {"px4": 12, "ardupilot": 3, "generic": 0}
"""MAV_AUTOPILOT values as QGroundControl stores them."""
VEHICLE = {"multirotor": 2, "fixed-wing": 1, "vtol": 20}
"""MAV_TYPE values (2: quadrotor)."""


def mission_file_stems(scenario: Scenario, plan: Plan) -> dict[tuple[int, int], str]:
    """The file stem of every flight's mission: ``<drone>-roundKK``, the drone id
    made safe by :func:`earlybird.io.files.safe_names` (the id itself stays
    intact inside the files)."""
    names = safe_names(d.id for d in scenario.drones)
    return {(u, k): f"{names[scenario.drones[u].id]}-round{k + 1:02d}"
            for u, k, _ in plan.flights()}


def export_file_names(scenario: Scenario, plan: Plan, fmt: str) -> list[str]:
    """The names of the files :func:`export_plan` writes in ``fmt``, in order."""
    if fmt in ("qgc", "wpl"):
        stems = mission_file_stems(scenario, plan)
        suffix = ".plan" if fmt == "qgc" else ".waypoints"
        return [f"{stems[u, k]}{suffix}" for u, k, _ in plan.flights()
                if k >= plan.fixed_rounds]
    return ["plan.geojson" if fmt == "geojson" else "plan.kml"]


DEFAULT_ALTITUDE_M = 50.0
"""Missions' flying height when neither the call nor the search areas give one."""


def mission_altitude(scenario: Scenario, altitude_m: float | None = None) -> float:
    """The missions' flying height: ``altitude_m``, else the one height all
    search areas that know theirs share (so that flights do not climb between
    their points and the rest), else :data:`DEFAULT_ALTITUDE_M`."""
    if altitude_m is not None:
        return altitude_m
    heights = {a.altitude_m for a in scenario.areas if a.altitude_m is not None}
    return heights.pop() if len(heights) == 1 else DEFAULT_ALTITUDE_M


def export_plan(scenario: Scenario, plan: Plan, fmt: str, directory: str | os.PathLike[str],
                altitude_m: float | None = None, firmware: str = "px4",
                vehicle: str = "multirotor", heading_deg: float | None = None,
                terrain_frame: str = "amsl",
                terrain_tolerance_m: float = DEFAULT_TERRAIN_TOLERANCE_M) -> list[Path]:
    """Write the plan in ``fmt`` under ``directory``; returns the files written.

    ``altitude_m``: the flying height (:func:`mission_altitude` when None). A
    search area's points are flown at the area's ``altitude_m`` where it has
    one, whatever ``altitude_m`` says: its footprint, and so its coverage,
    holds at that height only.

    ``heading_deg`` (0-360, clockwise from north) is the yaw of take-off and
    waypoints; by default none is given (NaN: the vehicle keeps its yaw mode).
    Every file is written directly in ``directory``, whatever the ids.
    QGC and WPL missions are written for the rounds still to fly only (after
    the plan's ``fixed_rounds``); GeoJSON and KML show the whole mission.

    Parameters
    ----------
    scenario
        The plan's scenario; QGC, WPL and KML need its map origin.
    plan
        What to export.
    fmt
        ``qgc`` (QGroundControl ``.plan`` per flight), ``wpl`` (MAVLink
        waypoint lists), ``kml`` or ``geojson``.
    directory
        Where the files go (created when missing).
    altitude_m
        Flying height above the take-off point (None: :func:`mission_altitude`).
    firmware
        A key of :data:`FIRMWARE`: ``px4``, ``ardupilot`` or ``generic`` (QGC files).
    vehicle
        A key of :data:`VEHICLE`: ``multirotor``, ``fixed-wing`` or ``vtol`` (QGC files).
    heading_deg
        The yaw of take-off and waypoints (None: the vehicle's yaw mode).
    terrain_frame
        Over terrain: ``amsl`` (heights above mean sea level, waypoints along
        the ground) or ``terrain`` (MAV_FRAME_GLOBAL_TERRAIN_ALT at ``agl_m``).
    terrain_tolerance_m
        Over terrain, in ``amsl``: how far the line between two waypoints may
        leave ``agl_m`` above the ground (> 0, less than ``agl_m``).

    Returns
    -------
    list of Path
        The files written.
    """
    if fmt not in EXPORT_FORMATS:
        raise ValueError(f"unknown format {fmt!r} (known: {', '.join(EXPORT_FORMATS)})")
    terrain = scenario.terrain
    if terrain is not None:
        if altitude_m is not None and abs(altitude_m - terrain.agl_m) > 1e-9 * terrain.agl_m:
            raise ValueError(f"--altitude: {altitude_m:g} m, but over terrain every flight is "
                             f"planned at agl_m {terrain.agl_m:g} m above the ground")
        altitude_m = terrain.agl_m
        if terrain_frame not in TERRAIN_FRAMES:
            raise ValueError(f"--terrain-frame: expected one of {', '.join(TERRAIN_FRAMES)}, "
                             f"got {terrain_frame!r}")
        if not (math.isfinite(terrain_tolerance_m) and 0 < terrain_tolerance_m < altitude_m):
            raise ValueError(f"--terrain-tolerance: must be > 0 and below agl_m "
                             f"{altitude_m:g}, got {terrain_tolerance_m:g}")
    altitude_m = mission_altitude(scenario, altitude_m)
    if not (math.isfinite(altitude_m) and altitude_m > 0):
        raise ValueError(f"--altitude: must be > 0, got {altitude_m}")
    if heading_deg is not None and not (math.isfinite(heading_deg) and 0 <= heading_deg < 360):
        raise ValueError(f"--heading: must be in [0, 360), got {heading_deg}")
    out = check_output_folder(directory)
    depots = to_lonlat(scenario, scenario.depot_xy)
    targets = to_lonlat(scenario, scenario.target_xy)
    yaw = math.nan if heading_deg is None else float(heading_deg)
    fences = geofence_polygons(scenario) if fmt == "qgc" else []
    written: list[Path] = []
    names = iter(export_file_names(scenario, plan, fmt))
    if fmt in ("qgc", "wpl"):
        for u, k, flight in plan.flights():
            if k < plan.fixed_rounds:
                continue  # flown already (a mission in progress): no mission to fly
            if terrain is None:
                items = _mission_items(scenario, u, flight, depots, targets, altitude_m, yaw)
                home = 0.0
            else:
                items = terrain_mission_items(scenario, u, flight, yaw, terrain_frame,
                                              terrain_tolerance_m)
                home = float(terrain.ground(scenario.depot_xy[u]))
            if fmt == "qgc":
                path = inside(out, next(names))
                text = json.dumps(_qgc_plan(scenario, u, depots, items, FIRMWARE[firmware],
                                            VEHICLE[vehicle], fences, home), indent=1,
                                  allow_nan=False)
            else:
                path = inside(out, next(names))
                text = _wpl(depots[u], items, home)
            atomic_write(path, text)
            written.append(path)
    elif fmt == "geojson":
        path = inside(out, next(names))
        atomic_write(path, json.dumps(plan_geojson(scenario, plan), indent=1, allow_nan=False))
        written.append(path)
    else:
        path = inside(out, next(names))
        atomic_write(path, plan_kml(scenario, plan))
        written.append(path)
    return written


def _mission_items(scenario: Scenario, drone: int, flight: tuple[int, ...], depots: Any,
                   targets: Any, altitude: float, yaw: float
                   ) -> list[tuple[int, int, list[float]]]:
    """(command, frame, [p1..p4, lat, lon, alt]) for take-off, speed, waypoints, return.

    After the take-off, MAV_CMD_DO_CHANGE_SPEED sets the drone's ground speed
    to its ``speed_mps`` (param 1 = 1: ground speed; param 3 = -1: throttle
    unchanged): the plan's times, and its energies in wind, assume that speed,
    and a vehicle would otherwise fly its own default (PX4's MPC_XY_CRUISE,
    ArduCopter's WPNAV_SPEED).

    A drone with a ``landing`` point ends with MAV_CMD_NAV_LAND there instead
    of returning to launch.

    Param 4 of TAKEOFF and WAYPOINT is the yaw: NaN unless a heading is given
    (MAVLink reads 0 as "face north", NaN as "keep the current yaw mode").
    With restricted airspace, every leg that bends around a zone gets a plain
    waypoint (hold 0) at each corner point, the return leg too: the vehicle
    then returns to launch from the last corner, in a straight free line.
    A search area's point (a target with ``area``) is followed by
    MAV_CMD_IMAGE_START_CAPTURE (camera 0: all, one image), which PX4,
    ArduPilot and QGroundControl take in missions: a picture at each point.
    """
    heights: dict[str | None, float] = {a.id: a.altitude_m for a in scenario.areas
                                        if a.altitude_m is not None}
    lon, lat = depots[drone]
    speed = float(scenario.drones[drone].speed_mps)  # what the plan's times and energies
    items = [(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT,  # assume: the ground speed
              [0.0, 0.0, 0.0, yaw, float(lat), float(lon), altitude]),
             (MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION,
              [SPEED_TYPE_GROUND, speed, -1.0, 0.0, 0.0, 0.0, 0.0])]
    stops = [int(v) for v in scenario.flight_nodes(drone, flight)]
    for leg, (a, b) in enumerate(zip(stops[:-1], stops[1:], strict=True)):
        corners = scenario.legs.path(a, b)[1:-1]
        if len(corners):
            for cl, ct in to_lonlat(scenario, corners):
                items.append((MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                              [0.0, 0.0, 0.0, yaw, float(ct), float(cl), altitude]))
        if leg == len(stops) - 2:
            break  # the depot: return to launch (or land at the landing point)
        tl, tt = targets[b]
        hold = float(scenario.targets[b].hover_s)
        items.append((MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                      [hold, 0.0, 0.0, yaw, float(tt), float(tl),
                       heights.get(scenario.targets[b].area, altitude)]))
        if scenario.targets[b].area is not None:  # a search area's point: one picture
            items.append((MAV_CMD_IMAGE_START_CAPTURE, MAV_FRAME_MISSION,
                          [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]))
    if scenario.drones[drone].landing is not None:  # land there, not back at launch
        (ll, lt), = to_lonlat(scenario, scenario.landing_xy[drone:drone + 1])
        items.append((MAV_CMD_NAV_LAND, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                      [0.0, 0.0, 0.0, yaw, float(lt), float(ll), 0.0]))
        return items
    items.append((MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                  [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    return items


def terrain_mission_items(scenario: Scenario, drone: int, flight: tuple[int, ...], yaw: float,
                          frame: str = "amsl",
                          tolerance_m: float = DEFAULT_TERRAIN_TOLERANCE_M
                          ) -> list[tuple[int, int, list[float]]]:
    """:func:`_mission_items` over terrain: every height at the ground +
    ``agl_m``.

    In ``amsl`` (MAV_FRAME_GLOBAL) each straight piece of the path (corners
    around zones included) gets waypoints where the line between two would
    leave ``agl_m`` +- ``tolerance_m`` above the ground
    (:func:`terrain_profile`); in ``terrain`` (MAV_FRAME_GLOBAL_TERRAIN_ALT)
    heights are ``agl_m`` and the autopilot follows the ground itself. The
    return leg is flown the same way to a waypoint over the depot, and only
    then MAV_CMD_NAV_RETURN_TO_LAUNCH, which descends there: a return at the
    autopilot's RTL height relative to home could meet a ridge on the way.
    A flight to a landing point flies there the same way and ends with
    MAV_CMD_NAV_LAND at it (its altitude the ground there in ``amsl``, 0 above
    the terrain otherwise).
    """
    terrain = scenario.terrain
    assert terrain is not None
    agl = terrain.agl_m
    amsl = frame == "amsl"
    mav_frame = MAV_FRAME_GLOBAL if amsl else MAV_FRAME_GLOBAL_TERRAIN_ALT
    stops = [int(v) for v in scenario.flight_nodes(drone, flight)]  # (to a landing point)
    # (planar point, hold s, capture) of every waypoint after the take-off
    points: list[Any] = [scenario.depot_xy[drone]]
    holds: list[float | None] = [None]  # None: the take-off
    captures = [False]
    for leg, (a, b) in enumerate(zip(stops[:-1], stops[1:], strict=True)):
        path = scenario.legs.path(a, b)
        last = leg == len(stops) - 2
        for piece in range(len(path) - 1):
            p, q = path[piece], path[piece + 1]
            if amsl:
                for x in terrain_profile(terrain, p, q, tolerance_m)[1:-1]:
                    points.append(x)
                    holds.append(0.0)
                    captures.append(False)
            points.append(q)
            end = piece == len(path) - 2
            holds.append(float(scenario.targets[b].hover_s) if end and not last else 0.0)
            captures.append(bool(end and not last and scenario.targets[b].area is not None))
    xy = np.asarray(points, dtype=float)
    ground = terrain.ground(xy)
    heights = ground + agl if amsl else np.full(len(xy), agl)
    lonlat = to_lonlat(scenario, xy)
    speed = float(scenario.drones[drone].speed_mps)
    items: list[tuple[int, int, list[float]]] = []
    for (lon, lat), height, hold, capture in zip(lonlat, heights, holds, captures,
                                                 strict=True):
        if hold is None:
            items.append((MAV_CMD_NAV_TAKEOFF, mav_frame,
                          [0.0, 0.0, 0.0, yaw, float(lat), float(lon), float(height)]))
            items.append((MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION,
                          [SPEED_TYPE_GROUND, speed, -1.0, 0.0, 0.0, 0.0, 0.0]))
            continue
        items.append((MAV_CMD_NAV_WAYPOINT, mav_frame,
                      [hold, 0.0, 0.0, yaw, float(lat), float(lon), float(height)]))
        if capture:
            items.append((MAV_CMD_IMAGE_START_CAPTURE, MAV_FRAME_MISSION,
                          [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]))
    if scenario.drones[drone].landing is not None:  # over it at agl_m, then land there
        (ll, lt), = lonlat[-1:]
        items.append((MAV_CMD_NAV_LAND, mav_frame,
                      [0.0, 0.0, 0.0, yaw, float(lt), float(ll),
                       float(ground[-1]) if amsl else 0.0]))
        return items
    items.append((MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                  [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    return items


def terrain_profile(terrain: Any, p: Any, q: Any, tolerance_m: float) -> Any:
    """The points (K, 2) from ``p`` to ``q`` (both included) at which a
    mission over ``terrain`` needs a waypoint so that the straight line
    between two consecutive ones, at the ground + ``agl_m`` at each, stays
    within ``tolerance_m`` of the ground + ``agl_m`` everywhere on the way.

    The ground is sampled every cell_m / 8 along the piece (it is bilinear
    between samples: curved within a cell, so a finer sampling than the
    spec's); from each waypoint the next is the farthest sample to which the
    line stays within 0.9 ``tolerance_m`` at every sample between (greedy:
    the fewest waypoints along a profile that a line may not leave). The
    tenth kept back covers the ground's bend between two samples (within a
    cell at most a 512th of its twist, h00 - h01 - h10 + h11)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    length = float(np.hypot(*(q - p)))
    n = max(1, int(math.ceil(length / (terrain.cell_m / 8))))
    t = np.arange(n + 1) / n
    xy = p[None, :] + t[:, None] * (q - p)[None, :]
    h = terrain.ground(xy)
    keep = [0]
    i = 0
    while i < n:
        j = i + 1
        while j < n:
            k = np.arange(i + 1, j + 2)
            chord = h[i] + (h[j + 1] - h[i]) * (k - i) / (j + 1 - i)
            if np.abs(chord - h[k]).max() > 0.9 * tolerance_m:
                break
            j += 1
        keep.append(j)
        i = j
    return xy[keep]


def geofence_polygons(scenario: Scenario) -> list[dict[str, Any]]:
    """QGroundControl's ``geoFence.polygons``: every no-fly zone as an exclusion
    fence, the boundary as an inclusion fence, vertices as [lat, lon].

    QGC fences have no holes: a zone's exterior ring is fenced whole (no
    flight can reach a hole from outside the zone anyway).
    """
    airspace = scenario.airspace
    if airspace is None:
        return []
    rings = [(False, zone.polygon) for zone in airspace.no_fly]
    if airspace.boundary is not None:
        rings.append((True, airspace.boundary))
    out = []
    for inclusion, ring in rings:
        lonlat = to_lonlat(scenario, ring)
        out.append({"inclusion": inclusion, "version": 1,
                    "polygon": [[float(lat), float(lon)] for lon, lat in lonlat]})
    return out


def _qgc_plan(scenario: Scenario, drone: int, depots: Any,
              items: list[tuple[int, int, list[float]]], firmware: int,
              vehicle: int, fences: list[dict[str, Any]] | None = None,
              home_amsl_m: float = 0.0) -> dict[str, Any]:
    lon, lat = depots[drone]
    speed = scenario.drones[drone].speed_mps
    simple = []
    for k, (command, frame, params) in enumerate(items, start=1):
        # QGroundControl writes a NaN parameter as null.
        p: list[float | None] = [None if math.isnan(v) else v for v in params]
        if command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            p = [0, 0, 0, 0, 0, 0, 0]
        simple.append({"autoContinue": True, "command": command, "doJumpId": k,
                       "frame": frame, "params": p, "type": "SimpleItem",
                       "AMSLAltAboveTerrain": None,
                       "Altitude": p[6] if command != MAV_CMD_NAV_RETURN_TO_LAUNCH else 0,
                       "AltitudeMode": QGC_ALTITUDE_MODE.get(frame, 1)})
    frames = {frame for command, frame, _ in items
              if command in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_TAKEOFF)}
    mode = QGC_ALTITUDE_MODE[frames.pop()] if len(frames) == 1 else 0  # 0: mixed
    return {
        "fileType": "Plan", "version": 1, "groundStation": "earlybird",
        "mission": {"version": 2, "firmwareType": firmware, "vehicleType": vehicle,
                    "cruiseSpeed": speed, "hoverSpeed": speed,
                    "globalPlanAltitudeMode": mode,
                    "plannedHomePosition": [float(lat), float(lon), float(home_amsl_m)],
                    "items": simple},
        "geoFence": {"version": 2, "circles": [], "polygons": fences or []},
        "rallyPoints": {"version": 2, "points": []},
    }


def _wpl(depot: Any, items: list[tuple[int, int, list[float]]], home_amsl_m: float = 0.0
         ) -> str:
    lon, lat = depot
    lines = ["QGC WPL 110",
             f"0\t1\t{MAV_FRAME_GLOBAL}\t{MAV_CMD_NAV_WAYPOINT}\t0\t0\t0\t0\t"
             f"{lat:.8f}\t{lon:.8f}\t{home_amsl_m:.6f}\t1"]
    for k, (command, frame, p) in enumerate(items, start=1):
        # NaN prints as "nan", which QGC and pymavlink read back as NaN.
        lines.append(f"{k}\t0\t{frame}\t{command}\t{p[0]:g}\t{p[1]:g}\t{p[2]:g}\t{p[3]:g}\t"
                     f"{p[4]:.8f}\t{p[5]:.8f}\t{p[6]:.6f}\t1")
    return "\n".join(lines) + "\n"


def plan_geojson(scenario: Scenario, plan: Plan) -> dict[str, Any]:
    """One LineString per flight, one Point per target with its round and time,
    one per drone's launch point (``role`` ``depot``) and one per landing
    point elsewhere (``role`` ``landing``, its drone's id as ``depot``, as the
    GeoJSON input names it)."""
    targets = to_lonlat(scenario, scenario.target_xy)
    depots = to_lonlat(scenario, scenario.depot_xy)
    features: list[dict[str, Any]] = []
    for u, drone in enumerate(scenario.drones):
        features.append({"type": "Feature", "properties": {"id": drone.id, "role": "depot"},
                         "geometry": {"type": "Point", "coordinates": depots[u].tolist()}})
    if scenario.has_landing:
        ends = to_lonlat(scenario, scenario.landing_xy)
        features += [{"type": "Feature", "properties": {"role": "landing", "depot": drone.id},
                      "geometry": {"type": "Point", "coordinates": ends[u].tolist()}}
                     for u, drone in enumerate(scenario.drones) if drone.landing is not None]
    seen: dict[int, tuple[str, int, float]] = {}
    for ring_role, ring_id, rings in airspace_rings(scenario):
        features.append({"type": "Feature", "properties": {"id": ring_id, "role": ring_role},
                         "geometry": {"type": "Polygon", "coordinates": [
                             _closed_lonlat(scenario, ring) for ring in rings]}})
    for area, share, half, full in _area_rounds(scenario, plan):
        features.append({"type": "Feature", "properties": {
            "id": area.id, "role": "area", "name": area.name, "value": area.value,
            "footprint_m": area.footprint_m, "seen_by_round": share,
            "half_seen_round": half, "fully_seen_round": full},
            "geometry": {"type": "Polygon", "coordinates": [
                _closed_lonlat(scenario, ring) for ring in (area.polygon, *area.holes)]}})
    for f in flight_times(scenario, plan):
        drone = scenario.drones[f.drone]
        coords = (flown_lonlat(scenario, f.drone, f.targets) if scenario.terrain is None
                  else flown_lonlat_alt(scenario, f.drone, f.targets).round(2)).tolist()
        features.append({"type": "Feature",
                         "geometry": {"type": "LineString", "coordinates": coords},
                         "properties": {"drone": drone.id, "round": f.round,
                                        "takeoff_s": round(f.takeoff_s, 1),
                                        "landing_s": round(f.landing_s, 1),
                                        "energy": round(f.energy, 3)}})
        for t, when in zip(f.targets, f.arrival_s, strict=True):
            seen.setdefault(t, (drone.id, f.round, when))
    for i, target in enumerate(scenario.targets):
        props: dict[str, Any] = {"id": target.id, "role": "target", "value": target.value}
        if i in seen:
            props.update(drone=seen[i][0], round=seen[i][1], inspection_s=round(seen[i][2], 1))
        else:
            props.update(drone=None, round=None, inspection_s=None)
        features.append({"type": "Feature", "properties": props,
                         "geometry": {"type": "Point", "coordinates": targets[i].tolist()}})
    return {"type": "FeatureCollection", "features": features}


def _area_rounds(scenario: Scenario, plan: Plan) -> list[tuple[Any, list[float], Any, Any]]:
    """Per search area: the share of its value seen by the end of each round,
    and the rounds in which half and all of it is seen (None: never)."""
    from earlybird.model.metrics import inspection_rounds
    from earlybird.model.timeline import area_progress

    if not scenario.areas:
        return []
    tau = inspection_rounds(scenario, plan.tours)
    progress = {(p.area, p.share): p.round for p in area_progress(scenario, plan)}
    out = []
    for area in scenario.areas:
        idx = [i for i, t in enumerate(scenario.targets) if t.area == area.id]
        values = scenario.values[idx]
        total = float(values.sum()) or 1.0
        share = [round(float(values[tau[idx] <= n].sum()) / total, 4)
                 for n in range(1, scenario.rounds + 1)]
        out.append((area, share, progress.get((area.id, 0.5)), progress.get((area.id, 1.0))))
    return out


def airspace_rings(scenario: Scenario) -> list[tuple[str, str | None, list[Any]]]:
    """(role, id, [exterior, *holes]) of every zone ("no-fly") and the boundary."""
    airspace = scenario.airspace
    if airspace is None:
        return []
    out: list[tuple[str, str | None, list[Any]]] = [
        ("no-fly", zone.id, [zone.polygon, *zone.holes]) for zone in airspace.no_fly]
    if airspace.boundary is not None:
        out.append(("boundary", None, [airspace.boundary]))
    return out


def _closed_lonlat(scenario: Scenario, ring: Any) -> list[list[float]]:
    lonlat = to_lonlat(scenario, ring).tolist()
    return [*lonlat, lonlat[0]]


def flown_lonlat(scenario: Scenario, drone: int, flight: Any) -> Any:
    """The polyline a flight flies, corner points included, as lon/lat."""
    return to_lonlat(scenario, scenario.legs.polyline(scenario.flight_nodes(drone, flight)))


def flown_lonlat_alt(scenario: Scenario, drone: int, flight: Any,
                     tolerance_m: float = DEFAULT_TERRAIN_TOLERANCE_M) -> Any:
    """Over terrain: the flight as (lon, lat, metres above sea level), from the
    depot's ground up to ``agl_m``, along the ground (the points the missions
    fly, :func:`terrain_profile`) and down again at the depot."""
    terrain = scenario.terrain
    assert terrain is not None
    depot = scenario.depot_node(drone)
    line = scenario.legs.polyline([depot, *[int(v) for v in flight], depot])
    points = [line[0]]
    for p, q in zip(line[:-1], line[1:], strict=True):
        points.extend(terrain_profile(terrain, p, q, tolerance_m)[1:])
    xy = np.asarray(points, dtype=float)
    height = terrain.ground(xy) + terrain.agl_m
    home = float(terrain.ground(xy[:1])[0])
    lonlat = to_lonlat(scenario, xy)
    out = np.column_stack([lonlat, height])
    return np.vstack([[*lonlat[0], home], out, [*lonlat[-1], home]])


_XML_INVALID = re.compile("[^\u0009\u000a\u000d\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def plan_kml(scenario: Scenario, plan: Plan) -> str:
    """The flights and every target as a KML document for Google Earth.

    Each drone has the colour it has in the plots and the report; targets
    never inspected are grey and say so. Built with ElementTree, so that any
    id or name is text in the document, never markup.
    """
    import xml.etree.ElementTree as ET

    ET.register_namespace("", KML_NS)

    def sub(parent: Any, tag: str, text: str | None = None, **attrs: str) -> Any:
        node = ET.SubElement(parent, f"{{{KML_NS}}}{tag}", attrs)
        if text is not None:
            node.text = _XML_INVALID.sub("\ufffd", text)  # XML 1.0 forbids some
        return node

    def style(sid: str, icon: str | None = None, line: str | None = None,
              poly: str | None = None, fill: bool = True) -> None:
        node = sub(doc, "Style", id=sid)
        # KML's schema orders the styles: IconStyle, LabelStyle, LineStyle, PolyStyle
        if icon is not None:
            sub(sub(node, "IconStyle"), "color", icon)
        if line is not None:
            line_style = sub(node, "LineStyle")
            sub(line_style, "color", line)
            sub(line_style, "width", "2")
        if poly is not None or not fill:
            poly_style = sub(node, "PolyStyle")
            if poly is not None:
                sub(poly_style, "color", poly)
            if not fill:
                sub(poly_style, "fill", "0")

    def coordinates(points: Any) -> str:
        return " ".join(f"{p[0]:.8f},{p[1]:.8f},{p[2] if len(p) > 2 else 0:.2f}"
                        for p in points)

    def placemark(name: str, style_id: str, description: str | None = None) -> Any:
        mark = sub(doc, "Placemark")
        sub(mark, "name", name)
        if description is not None:
            sub(mark, "description", description)
        sub(mark, "styleUrl", f"#{style_id}")
        return mark

    def polygon(mark: Any, rings: Any) -> None:
        shape = sub(mark, "Polygon")
        for k, ring in enumerate(rings):
            loop = sub(sub(shape, "outerBoundaryIs" if k == 0 else "innerBoundaryIs"),
                       "LinearRing")
            sub(loop, "coordinates", coordinates(_closed_lonlat(scenario, ring)))

    targets = to_lonlat(scenario, scenario.target_xy)
    flights = flight_times(scenario, plan)
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = sub(root, "Document")
    sub(doc, "name", scenario.name or "earlybird plan")
    for u in range(scenario.num_drones):
        colour = kml_colour(DRONE_COLOURS[u % len(DRONE_COLOURS)])
        style(f"d{u}", icon=colour, line=colour)
    style("uninspected", icon=kml_colour(UNINSPECTED))
    style("no-fly", line="ff0000cc", poly="4d0000cc")
    style("boundary", line="ff333333", fill=False)
    for k, opacity in enumerate(shading(scenario.areas)):  # darker: more value per m2
        style(f"area{k}", line="ff00a0ff", poly=f"{round(255 * opacity):02x}00a0ff")
    for role, ring_id, rings in airspace_rings(scenario):
        name = "boundary" if role == "boundary" else f"no-fly zone {ring_id}"
        polygon(placemark(name, role), rings)
    for k, (area, _, half, full) in enumerate(_area_rounds(scenario, plan)):
        seen_text = (f"half seen in round {half}" if half else "never half seen") + (
            f", all in round {full}" if full else "")
        polygon(placemark(f"area {area.id}", f"area{k}", f"value {area.value:g}, {seen_text}"),
                (area.polygon, *area.holes))
    for f in flights:
        mark = placemark(f"{scenario.drones[f.drone].id} round {f.round}", f"d{f.drone}")
        if scenario.terrain is None:
            sub(sub(mark, "LineString"), "coordinates",
                coordinates(flown_lonlat(scenario, f.drone, f.targets)))
        else:  # above sea level, along the ground: Google Earth draws it over the hills
            line = sub(mark, "LineString")
            sub(line, "altitudeMode", "absolute")
            sub(line, "coordinates",
                coordinates(flown_lonlat_alt(scenario, f.drone, f.targets)))
    if scenario.has_landing:
        ends = to_lonlat(scenario, scenario.landing_xy)
        for u, d in enumerate(scenario.drones):
            if d.landing is not None:
                mark = placemark(f"landing point of {d.id}", f"d{u}",
                                 "its flights end here (a recovery point)")
                sub(sub(mark, "Point"), "coordinates", coordinates([ends[u]]))
    seen: set[int] = set()
    for f in flights:
        for t, when in zip(f.targets, f.arrival_s, strict=True):
            if t in seen:
                continue
            seen.add(t)
            mark = placemark(scenario.targets[t].id, f"d{f.drone}",
                             f"round {f.round}, drone {scenario.drones[f.drone].id}, "
                             f"at {when:.0f} s")
            sub(sub(mark, "Point"), "coordinates", coordinates([targets[t]]))
    for t in range(scenario.num_targets):
        if t not in seen:
            mark = placemark(scenario.targets[t].id, "uninspected", "not inspected")
            sub(sub(mark, "Point"), "coordinates", coordinates([targets[t]]))
    ET.indent(root, space="")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def missions_zip(scenario: Scenario, plan: Plan, plan_file: Mapping[str, Any] | None = None
                 ) -> bytes:
    """Everything a ground crew takes to the field, as one zip: the QGC
    ``.plan`` (``qgc/``) and WPL (``wpl/``) missions of every flight still to
    fly, the KML and GeoJSON of the whole mission, the plan file (``plan_file``
    as given, else :func:`~earlybird.io.formats.plan_to_dict` of ``plan``) and
    the scenario file. Names inside the zip come from
    :func:`mission_file_stems` (safe whatever the ids)."""
    import io
    import tempfile
    import zipfile

    from earlybird.io.formats import plan_to_dict, scenario_to_dict

    data = dict(plan_file) if plan_file is not None else plan_to_dict(plan, scenario)
    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory() as folder, \
            zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        for fmt, sub in (("qgc", "qgc"), ("wpl", "wpl"), ("geojson", ""), ("kml", "")):
            out = Path(folder) / fmt
            out.mkdir()
            for path in export_plan(scenario, plan, fmt, out):
                zf.write(path, f"{sub}/{path.name}" if sub else path.name)
        zf.writestr("plan.json", json.dumps(data, indent=1))
        zf.writestr("scenario.json", json.dumps(scenario_to_dict(scenario), indent=1))
    return buffer.getvalue()
