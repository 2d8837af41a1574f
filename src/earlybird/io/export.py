"""Missions for ground stations: QGroundControl plans, QGC WPL, GeoJSON, KML.

Coordinates go back to lon/lat through the scenario's projection (see
:mod:`earlybird.io.geo`). Altitudes are relative to the take-off point.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

from earlybird.io.geo import to_lonlat
from earlybird.plan import Plan
from earlybird.scenario import Scenario
from earlybird.timeline import flight_times

EXPORT_FORMATS = ("qgc", "wpl", "geojson", "kml")

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
FIRMWARE = {"px4": 12, "ardupilot": 3, "generic": 0}
"""MAV_AUTOPILOT values as QGroundControl stores them."""
VEHICLE = {"multirotor": 2, "fixed-wing": 1, "vtol": 20}
"""MAV_TYPE values (2: quadrotor)."""


def export_plan(scenario: Scenario, plan: Plan, fmt: str, directory: str | os.PathLike[str],
                altitude_m: float = 50.0, firmware: str = "px4",
                vehicle: str = "multirotor") -> list[Path]:
    """Write the plan in ``fmt`` under ``directory``; returns the files written."""
    if fmt not in EXPORT_FORMATS:
        raise ValueError(f"unknown format {fmt!r} (known: {', '.join(EXPORT_FORMATS)})")
    if not altitude_m > 0:
        raise ValueError(f"--altitude: must be > 0, got {altitude_m}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    depots = to_lonlat(scenario, scenario.depot_xy)
    targets = to_lonlat(scenario, scenario.target_xy)
    written: list[Path] = []
    if fmt in ("qgc", "wpl"):
        for u, rounds in enumerate(plan.tours):
            for k, flight in enumerate(rounds):
                if not flight:
                    continue
                stem = f"{scenario.drones[u].id}-round{k + 1:02d}"
                items = _mission_items(scenario, u, flight, depots, targets, altitude_m)
                if fmt == "qgc":
                    path = out / f"{stem}.plan"
                    path.write_text(json.dumps(_qgc_plan(scenario, u, depots, items, altitude_m,
                                                         FIRMWARE[firmware], VEHICLE[vehicle]),
                                               indent=1))
                else:
                    path = out / f"{stem}.waypoints"
                    path.write_text(_wpl(depots[u], items))
                written.append(path)
    elif fmt == "geojson":
        path = out / "plan.geojson"
        path.write_text(json.dumps(plan_geojson(scenario, plan), indent=1))
        written.append(path)
    else:
        path = out / "plan.kml"
        path.write_text(plan_kml(scenario, plan))
        written.append(path)
    return written


def _mission_items(scenario: Scenario, drone: int, flight: tuple[int, ...], depots: Any,
                   targets: Any, altitude: float) -> list[tuple[int, int, list[float]]]:
    """(command, frame, [p1..p4, lat, lon, alt]) for take-off, waypoints, return."""
    lon, lat = depots[drone]
    items = [(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT,
              [0.0, 0.0, 0.0, 0.0, float(lat), float(lon), altitude])]
    for t in flight:
        tl, tt = targets[t]
        hold = float(scenario.targets[t].hover_s)
        items.append((MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                      [hold, 0.0, 0.0, 0.0, float(tt), float(tl), altitude]))
    items.append((MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                  [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    return items


def _qgc_plan(scenario: Scenario, drone: int, depots: Any,
              items: list[tuple[int, int, list[float]]], altitude: float, firmware: int,
              vehicle: int) -> dict[str, Any]:
    lon, lat = depots[drone]
    speed = scenario.drones[drone].speed_mps
    simple = []
    for k, (command, frame, params) in enumerate(items, start=1):
        p = list(params)
        if command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            p = [0, 0, 0, 0, 0, 0, 0]
        simple.append({"autoContinue": True, "command": command, "doJumpId": k,
                       "frame": frame, "params": p, "type": "SimpleItem",
                       "AMSLAltAboveTerrain": None,
                       "Altitude": p[6] if command != MAV_CMD_NAV_RETURN_TO_LAUNCH else 0,
                       "AltitudeMode": 1})
    return {
        "fileType": "Plan", "version": 1, "groundStation": "earlybird",
        "mission": {"version": 2, "firmwareType": firmware, "vehicleType": vehicle,
                    "cruiseSpeed": speed, "hoverSpeed": speed,
                    "globalPlanAltitudeMode": 1,
                    "plannedHomePosition": [float(lat), float(lon), 0.0], "items": simple},
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def _wpl(depot: Any, items: list[tuple[int, int, list[float]]]) -> str:
    lon, lat = depot
    lines = ["QGC WPL 110",
             f"0\t1\t{MAV_FRAME_GLOBAL}\t{MAV_CMD_NAV_WAYPOINT}\t0\t0\t0\t0\t"
             f"{lat:.8f}\t{lon:.8f}\t0.000000\t1"]
    for k, (command, frame, p) in enumerate(items, start=1):
        lines.append(f"{k}\t0\t{frame}\t{command}\t{p[0]:g}\t{p[1]:g}\t{p[2]:g}\t{p[3]:g}\t"
                     f"{p[4]:.8f}\t{p[5]:.8f}\t{p[6]:.6f}\t1")
    return "\n".join(lines) + "\n"


def plan_geojson(scenario: Scenario, plan: Plan) -> dict[str, Any]:
    """One LineString per flight, one Point per target with its round and time."""
    depots = to_lonlat(scenario, scenario.depot_xy)
    targets = to_lonlat(scenario, scenario.target_xy)
    features: list[dict[str, Any]] = []
    seen: dict[int, tuple[str, int, float]] = {}
    for f in flight_times(scenario, plan):
        drone = scenario.drones[f.drone]
        coords = [depots[f.drone].tolist()] + [targets[t].tolist() for t in f.targets] + [
            depots[f.drone].tolist()]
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


_KML_COLOURS = ["ff1f77b4", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c",
                "ffc277e3", "ff7f7f7f", "ff22bdbc", "ffcfbe17"]


def plan_kml(scenario: Scenario, plan: Plan) -> str:
    """The flights and targets as a KML document for Google Earth."""
    depots = to_lonlat(scenario, scenario.depot_xy)
    targets = to_lonlat(scenario, scenario.target_xy)
    flights = flight_times(scenario, plan)
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>',
             f"<name>{escape(scenario.name or 'earlybird plan')}</name>"]
    for u in range(scenario.num_drones):
        colour = _KML_COLOURS[u % len(_KML_COLOURS)]
        parts.append(f'<Style id="d{u}"><LineStyle><color>{colour}</color><width>2</width>'
                     f"</LineStyle><IconStyle><color>{colour}</color></IconStyle></Style>")
    for f in flights:
        coords = " ".join(f"{x:.8f},{y:.8f},0" for x, y in
                          [depots[f.drone], *[targets[t] for t in f.targets], depots[f.drone]])
        parts.append(f"<Placemark><name>{escape(scenario.drones[f.drone].id)} round {f.round}"
                     f"</name><styleUrl>#d{f.drone}</styleUrl><LineString><coordinates>"
                     f"{coords}</coordinates></LineString></Placemark>")
    for f in flights:
        for t, when in zip(f.targets, f.arrival_s, strict=True):
            x, y = targets[t]
            parts.append(f"<Placemark><name>{escape(scenario.targets[t].id)}</name>"
                         f"<description>round {f.round}, drone "
                         f"{escape(scenario.drones[f.drone].id)}, at {when:.0f} s</description>"
                         f"<styleUrl>#d{f.drone}</styleUrl><Point><coordinates>{x:.8f},{y:.8f},0"
                         f"</coordinates></Point></Placemark>")
    parts.append("</Document></kml>")
    return "\n".join(parts) + "\n"
