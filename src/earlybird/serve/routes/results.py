"""A job's results: its flights for the map, and the downloads."""

from __future__ import annotations

import json
import tempfile
from dataclasses import replace
from typing import Any, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response

from earlybird.serve.served import (
    ApiError,
    ServedDep,
    _attachment,
    _parse_origin,
)

router = APIRouter()


@router.get("/api/jobs/{job_id}/flights", tags=["results"])
def job_flights(s: ServedDep, job_id: str) -> dict[str, Any]:
    """Each flight of the job's plan: drone, round, targets, the polyline
    it flies in scenario metres (corners around no-fly zones included),
    take-off and landing times and energy, and over terrain its ``profile``
    (``distance``, ``ground`` and ``height`` along its path, metres); for the
    map, the timeline and the terrain profile."""
    from earlybird.io.formats import plan_from_dict
    from earlybird.model.timeline import flight_times

    job, sid, scenario = s.with_plan(job_id)
    plan = plan_from_dict(job["plan"], scenario, source="plan")
    flights = []
    if scenario.terrain is not None:
        from earlybird.report.relief import flight_profile
    for f in flight_times(scenario, plan):
        line = scenario.legs.polyline(scenario.flight_nodes(f.drone, f.targets))
        flights.append({"drone": scenario.drones[f.drone].id, "round": f.round,
                        "targets": [scenario.targets[i].id for i in f.targets],
                        "takeoff_s": f.takeoff_s, "landing_s": f.landing_s,
                        "energy": f.energy, "arrival_s": list(f.arrival_s),
                        "polyline": [[round(float(x), 2), round(float(y), 2)]
                                     for x, y in line]})
        if scenario.terrain is not None:
            flights[-1]["profile"] = flight_profile(scenario, f.drone, f.targets)
    return {"scenario_id": sid, "fixed_rounds": plan.fixed_rounds, "flights": flights}

@router.get("/api/jobs/{job_id}/download/{name}", tags=["results"])
def download(s: ServedDep, job_id: str,
             name: Literal["plan.json", "scenario.json", "missions.zip", "report.html",
                           "plan.geojson", "plan.kml"],
             origin: str | None = Query(
                 None, description="LON,LAT: the map origin for a scenario in metres "
                                   "that has none (map downloads need one)")) -> Response:
    """The plan, its scenario, the missions (a zip of QGC ``.plan`` and WPL
    files per drone and round still to fly, KML, GeoJSON, the plan and
    the scenario), or the HTML report."""
    from earlybird.io.formats import plan_from_dict, scenario_to_dict

    job, sid, scenario = s.with_plan(job_id)
    if origin is not None:
        lonlat = _parse_origin(origin)
        if scenario.geo_origin is not None and \
                tuple(scenario.geo_origin) != lonlat:
            raise ApiError(400, "origin: the scenario has its own map origin "
                                f"{list(scenario.geo_origin)}; its coordinates depend on it")
        scenario = replace(scenario, geo_origin=lonlat)
    stem = f"earlybird-{job_id}"
    if name == "plan.json":
        return _attachment(json.dumps(job["plan"], indent=1), f"{stem}-plan.json",
                           "application/json")
    if name == "scenario.json":
        return _attachment(json.dumps(scenario_to_dict(scenario), indent=1),
                           f"{stem}-scenario.json", "application/json")
    plan = plan_from_dict(job["plan"], scenario, source="plan")
    if name == "report.html":
        from earlybird.report.html import plan_report_html

        return _attachment(plan_report_html(scenario, plan), f"{stem}-report.html",
                           "text/html")
    from earlybird.io.export import export_plan, missions_zip

    if name in ("plan.geojson", "plan.kml"):
        fmt = "geojson" if name == "plan.geojson" else "kml"
        with tempfile.TemporaryDirectory() as folder:
            path = export_plan(scenario, plan, fmt, folder)[0]
            kind = "application/geo+json" if fmt == "geojson" else \
                "application/vnd.google-earth.kml+xml"
            return _attachment(path.read_bytes(), f"{stem}-{name}", kind)
    return _attachment(missions_zip(scenario, plan, job["plan"]), f"{stem}-missions.zip",
                       "application/zip")
