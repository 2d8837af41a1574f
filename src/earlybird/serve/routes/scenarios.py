"""Scenarios, the server's health, calibration from flight logs, a forecast error's members."""

from __future__ import annotations

import asyncio
import tempfile
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from fastapi import APIRouter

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
def health() -> dict[str, Any]:
    """The server is up; its version and the solvers it offers."""
    from earlybird.colours import DRONE_COLOURS
    from earlybird.solvers import SOLVERS

    return {"ok": True, "version": __version__, "solvers": sorted(SOLVERS),
            "colours": list(DRONE_COLOURS)}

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
