"""Scenarios, the server's health, calibration from flight logs, a forecast error's members."""

from __future__ import annotations

import asyncio
import tempfile
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from fastapi import APIRouter
from fastapi.responses import Response

from earlybird import __version__
from earlybird.errors import InputError, short
from earlybird.serve.schemas import (
    CalibrateIn,
    ScenarioIn,
    SpreadIn,
)
from earlybird.serve.served import (
    ApiError,
    ServedDep,
    _heavy,
    _parse_scenario,
    _shown,
    _written_logs,
)

router = APIRouter()


@router.get("/api/health", tags=["server"])
def health(s: ServedDep) -> dict[str, Any]:
    """The server is up; its version, the solvers it offers, and whether it
    draws a basemap (``serve --basemap``)."""
    from earlybird.colours import DRONE_COLOURS
    from earlybird.solvers import SOLVERS

    return {"ok": True, "version": __version__, "solvers": sorted(SOLVERS),
            "colours": list(DRONE_COLOURS), "basemap": s.basemap is not None}


@router.get("/api/scenarios/{scenario_id}/relief.png", tags=["scenarios"],
            response_class=Response)
async def relief_picture(s: ServedDep, scenario_id: str) -> Response:
    """The stored scenario's terrain, shaded (light from the north-west), as a
    PNG over the terrain's grid (x0..x1, y0..y1 of its samples, north up)."""
    scenario = s.scenario_obj(scenario_id)
    if scenario.terrain is None:
        raise ApiError(404, f"scenario {short(scenario_id)} has no terrain")
    from earlybird.report.relief import hillshade_png

    png, _ = await asyncio.to_thread(hillshade_png, scenario)
    return Response(png, media_type="image/png")


@router.get("/api/scenarios/{scenario_id}/basemap.png", tags=["scenarios"],
            response_class=Response)
async def basemap_picture(s: ServedDep, scenario_id: str, x0: float, y0: float, x1: float,
                          y1: float, width: int = 1200) -> Response:
    """The server's basemap (``serve --basemap``, an MBTiles archive) over the
    planar rectangle x0..x1, y0..y1 of the stored scenario (which needs its map
    origin), as a PNG ``width`` pixels wide, north up: the page lays it under
    the plan. No network: the tiles come from the archive."""
    import math

    if s.basemap is None:
        raise ApiError(404, "no basemap: the server was started without --basemap")
    values = (x0, y0, x1, y1)
    if not all(math.isfinite(v) for v in values) or not (x0 < x1 and y0 < y1):
        raise ApiError(400, f"x0, y0, x1, y1: a rectangle of finite numbers, got {values}")
    if max(x1 - x0, y1 - y0) > 400_000:
        raise ApiError(400, "x0, y0, x1, y1: at most 400 km across")
    if not 16 <= width <= 1600:
        raise ApiError(400, f"width: in 16..1600, got {width}")
    scenario = s.scenario_obj(scenario_id)
    from earlybird.report.relief import basemap_png

    try:
        png = await asyncio.to_thread(basemap_png, scenario, s.basemap, values, width)
    except InputError as exc:
        raise ApiError(400, str(exc).replace(s.basemap, "the basemap")) from None
    return Response(png, media_type="image/png")

@router.post("/api/scenarios", status_code=201, tags=["scenarios"])
async def create_scenario(s: ServedDep, body: ScenarioIn) -> dict[str, Any]:
    """Validate a scenario (earlybird.scenario/1 JSON, or GeoJSON with settings)
    as the command line does, store it and return it normalised. Search
    areas without points get them (``earlybird areas``), counted from the
    areas first: more than the server's ``--max-targets`` is refused before
    any is made. Heavy requests (areas, many targets) are parsed in a
    process of their own: the server goes on answering meanwhile."""
    request = body.model_dump()
    if _heavy(body.scenario):
        loop = asyncio.get_running_loop()
        try:
            normalised, summary = await loop.run_in_executor(
                s.planners.parser(), _parse_scenario, request, s.max_targets)
        except BrokenProcessPool:  # the parser died (out of memory?): a new one next time
            s.planners.forget_parser()
            raise ApiError(500, "internal error: the scenario parser stopped (out of "
                                "memory?); try again, or a smaller scenario") from None
    else:
        normalised, summary = await asyncio.to_thread(_parse_scenario, request,
                                                      s.max_targets)
    sid = s.store.add_scenario(normalised)
    return {"id": sid, "scenario": normalised, "summary": summary}

@router.get("/api/scenarios/{scenario_id}", tags=["scenarios"])
def get_scenario(s: ServedDep, scenario_id: str) -> dict[str, Any]:
    """The stored scenario (earlybird.scenario/1)."""
    body = s.store.scenario(scenario_id)
    if body is None:
        raise ApiError(404, f"no scenario {short(scenario_id)}")
    return body

@router.post("/api/calibrate", tags=["scenarios"])
def calibrate_from_logs(body: CalibrateIn) -> dict[str, Any]:
    """Flight logs (base64) to an energy profile, as ``earlybird calibrate
    --json``: the linear and rotary-wing models fitted to the logged
    power, their R^2 and leave-one-flight-out errors, and the battery
    capacity a log states (``battery``, in ``units``; null where none
    does). Its ``linear`` and ``rotary_wing`` objects are scenario energy
    models; batteries must then be in the same units. Needs earlybird[logs]."""

    from earlybird.io.flightlogs import read_log
    from earlybird.operations.calibrate import UNITS, calibrate

    with tempfile.TemporaryDirectory(prefix="earlybird-logs-") as tmp:
        paths, shown = _written_logs(body.logs, tmp)
        try:
            logs = [read_log(path) for path in paths]
            cal = calibrate(logs, window_s=body.window_s)
        except (InputError, ValueError) as exc:
            raise ApiError(400, _shown(exc, shown)) from None
    profile = cal.to_dict(body.units)
    for flight in profile["flights"]:  # the server's temporary names: the uploads'
        flight["log"] = shown.get(flight["log"], flight["log"])
    stated = [log.battery_wh for log in logs if log.battery_wh is not None]
    profile["battery"] = min(stated) * UNITS[body.units] if stated else None
    return profile

@router.post("/api/wind/spread", tags=["scenarios"])
def wind_spread(body: SpreadIn) -> dict[str, Any]:
    """The ensemble members a forecast error adds around a nominal wind
    (``RoundWind.spread``, as ``generate --wind-error-mps``): the page adds
    these, so that there is one definition of them."""
    from earlybird.model.wind import RoundWind, WindVector

    made = RoundWind(WindVector(body.speed_mps, body.from_deg)).spread(body.error_mps)
    return {"members": [m.to_dict() for m in made.ensemble]}
