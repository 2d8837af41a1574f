"""What the web planner's routes share: the server's state (:class:`Served`,
a dependency of every route), the one-line refusal (:class:`ApiError`), and
the helpers that turn requests into jobs and files."""

from __future__ import annotations

import math
import tempfile
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any

from fastapi import Depends, Request
from fastapi.responses import Response

from earlybird.errors import InputError, one_line, printable, short
from earlybird.serve.pool import Workers
from earlybird.serve.schemas import (
    LogIn,
)
from earlybird.serve.store import JobStatus, Store
from earlybird.validate import parse_lon_lat

TERMINAL = tuple(status for status in JobStatus if status.over)
MAX_TIME_LIMIT_S = 3600.0
"""The longest job a request may ask for (``earlybird serve --max-time-limit``)."""
MAX_SERVED_TARGETS = 100_000
"""Targets a scenario may have on the web planner by default (serve --max-targets):
a 10 km x 10 km area at 40 m is about 97,000 points."""


class ApiError(Exception):
    """A request the API refuses: status code and a one-line message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


def _written_logs(logs: list[LogIn], folder: str) -> tuple[list[str], dict[str, str]]:
    """Uploaded logs written into ``folder`` as ``log<k><suffix>`` (a name never
    becomes a path): their paths, and each path's label for messages."""
    import base64
    import binascii

    from earlybird.io.flightlogs import LOG_SUFFIXES

    paths, shown = [], {}
    for k, item in enumerate(logs):
        suffix = Path(item.name).suffix.lower()
        if suffix not in LOG_SUFFIXES:
            raise ApiError(400, f"logs[{k}].name: {short(item.name)} is not a known flight log "
                                f"(known: {', '.join(sorted(LOG_SUFFIXES))})")
        try:
            raw = base64.b64decode(item.data, validate=True)
        except (binascii.Error, ValueError):
            raise ApiError(400, f"logs[{k}].data: not base64") from None
        path = str(Path(folder) / f"log{k}{suffix}")
        Path(path).write_bytes(raw)
        paths.append(path)
        shown[path] = f"logs[{k}] ({printable(item.name, 60)})"
    return paths, shown


def _written_dem(dem: dict[str, Any], folder: str) -> str:
    """An uploaded DEM written into ``folder`` (a name never becomes a path:
    ``dem.tif``, or an SRTM tile's own name, which GDAL reads its place from)."""
    import base64
    import binascii
    import re

    name = str(dem.get("name", ""))
    tile = re.fullmatch(r"[NSns]\d{2}[EWew]\d{3}\.hgt", Path(name).name)
    suffix = Path(name).suffix.lower()
    if tile is None and suffix not in (".tif", ".tiff"):
        raise ApiError(400, f"dem.name: {short(name)} is not a GeoTIFF (.tif, .tiff) or an "
                            "SRTM tile (like N32W098.hgt)")
    try:
        raw = base64.b64decode(str(dem.get("data", "")), validate=True)
    except (binascii.Error, ValueError):
        raise ApiError(400, "dem.data: not base64") from None
    path = Path(folder) / (Path(name).name.upper().replace(".HGT", ".hgt") if tile else "dem.tif")
    path.write_bytes(raw)
    return str(path)


def _shown(exc: Exception, shown: dict[str, str]) -> str:
    """The error in one line, the server's temporary paths replaced by the uploads' labels."""
    message = str(exc)
    for path, label in shown.items():
        message = message.replace(path, label)
    return one_line(message)


def _parse_origin(text: str) -> tuple[float, float]:
    try:
        return parse_lon_lat(text)
    except ValueError as exc:
        raise ApiError(400, f"origin: {exc}") from None


def _job_params(method: str, time_limit: float | None, seed: int, reserve: float,
                max_time_limit: float = MAX_TIME_LIMIT_S) -> dict[str, Any]:
    from earlybird.solvers import SOLVERS

    if method not in SOLVERS:
        raise ApiError(400, f"method: unknown solver {short(method)} (known: "
                            f"{', '.join(sorted(SOLVERS))})")
    from earlybird.solvers.params import time_limit_ok

    try:  # (the command line's own check, after this server's own limit)
        if not (time_limit is not None and math.isfinite(time_limit)
                and time_limit > max_time_limit):
            time_limit_ok(time_limit)
    except ValueError as exc:
        raise ApiError(400, str(exc)) from None
    if time_limit is not None and time_limit > max_time_limit:
        raise ApiError(400, f"time_limit: at most {max_time_limit:g} s on this server "
                            f"(earlybird serve --max-time-limit), got {time_limit:g}")
    if not (math.isfinite(reserve) and 0.0 <= reserve < 1.0):  # as plan --reserve
        raise ApiError(400, f"reserve: must be in [0, 1), got {short(reserve)}")
    return {"method": method, "time_limit": time_limit, "seed": int(seed),
            "reserve": float(reserve), "max_time_limit": float(max_time_limit)}


def _job_or_404(store: Store, job_id: str) -> dict[str, Any]:
    job = store.job(job_id)
    if job is None:
        raise ApiError(404, f"no job {short(job_id)}")
    return job


def _public(job: dict[str, Any], with_plan: bool) -> dict[str, Any]:
    keys = ["id", "created", "scenario_id", "kind", "params", "parent", "status", "progress",
            "summary", "error", "started", "finished", "result_scenario_id"]
    out = {k: job.get(k) for k in keys}
    if with_plan:
        out["plan"] = job.get("plan")
        out["events"] = job.get("events")
    return out


HEAVY_TARGETS = 20_000
"""A scenario request with search areas, or more targets than this, is parsed
in a process of its own (:func:`_parse_scenario`)."""


def _heavy(data: Any) -> bool:
    """Whether parsing ``data`` may take seconds: areas to derive points for,
    or many targets."""
    if not isinstance(data, dict):
        return False
    if data.get("type") == "FeatureCollection":
        features = data.get("features")
        return isinstance(features, list) and (len(features) > HEAVY_TARGETS or any(
            isinstance(f, dict) and isinstance(f.get("properties"), dict)
            and f["properties"].get("role") == "area" for f in features))
    targets = data.get("targets")
    return bool(data.get("areas")) or (isinstance(targets, list)
                                       and len(targets) > HEAVY_TARGETS)


def _parse_scenario(request: dict[str, Any], max_targets: int
                    ) -> tuple[dict[str, Any], dict[str, Any]]:
    """A ``POST /api/scenarios`` body to (the normalised scenario, its
    summary); InputError (400) for anything wrong, in one line."""
    from earlybird.io.formats import scenario_from_dict, scenario_to_dict

    data = request["scenario"]
    settings, settings_toml = request.get("settings"), request.get("settings_toml")
    wind_settings: dict[str, Any] = {}
    if data.get("type") == "FeatureCollection":
        from earlybird.io.geo import check_settings, scenario_from_geojson

        conf: dict[str, Any] = {}
        if settings_toml is not None:
            from earlybird.io.inputs import parse_toml

            conf = parse_toml(settings_toml, "settings_toml")
            check_settings(conf, "settings_toml")
        if settings:
            check_settings(settings, "settings")
        dem = request.get("dem")
        with tempfile.TemporaryDirectory() as folder:
            terrain_file = _written_dem(dem, folder) if dem else None
            try:
                scenario = scenario_from_geojson(
                    data, "scenario", conf | (settings or {}), files=False,
                    terrain_file=terrain_file,
                    terrain_label=f"dem ({printable(dem['name'], 60)})" if dem else None)
            except InputError as exc:
                raise InputError(_shown(exc, {terrain_file: "dem"} if terrain_file else {})
                                 ) from None
        embedded = data.get("earlybird") if isinstance(data.get("earlybird"), dict) else {}
        for layer in (embedded, conf, settings or {}):  # the later replaces the earlier
            if isinstance(layer.get("wind"), dict):
                wind_settings = layer["wind"]
    else:
        if settings or settings_toml is not None:
            raise InputError("settings: apply to GeoJSON input only (edit the "
                             "earlybird.scenario/1 document instead)")
        scenario = scenario_from_dict(data, source="scenario")
    origin = request.get("origin")
    if origin is not None:
        lon, lat = origin
        if not (math.isfinite(lon) and math.isfinite(lat) and -180 <= lon <= 180
                and -90 <= lat <= 90):
            raise InputError(f"origin: expected (lon, lat) in degrees, got {short(list(origin))}")
        scenario = replace(scenario, geo_origin=(float(lon), float(lat)))
    if len(scenario.targets) > max_targets:
        raise InputError(f"targets: {len(scenario.targets):,}, more than the {max_targets:,} "
                         "this server plans (serve --max-targets)")
    if scenario.areas:  # areas drawn or imported: their points, as `earlybird areas`
        from earlybird.operations.areas import (
            areas_without_points,
            refuse_too_many_points,
            with_area_points,
        )

        if areas_without_points(scenario):  # counted from the areas, before any point
            refuse_too_many_points(scenario, max_targets,
                                   "targets this server plans (serve --max-targets)")
        scenario = with_area_points(scenario)
    summary = _scenario_summary(scenario)
    # the members a settings file's forecast error made (the page's Forecast error box)
    summary["wind_error_mps"] = float(wind_settings.get("error_mps", 0.0) or 0.0) + float(
        wind_settings.get("gust_mps", 0.0) or 0.0)
    return scenario_to_dict(scenario), summary


def _scenario_summary(scenario: Any) -> dict[str, Any]:
    airspace = scenario.airspace
    return {"name": scenario.name, "targets": scenario.num_targets,
            "drones": scenario.num_drones, "rounds": scenario.rounds,
            "weights": scenario.weights_label,
            "no_fly": 0 if airspace is None else len(airspace.no_fly),
            "boundary": bool(airspace is not None and airspace.boundary is not None),
            "geo": scenario.geo_origin is not None}


def _attachment(content: str | bytes, filename: str, media_type: str) -> Response:
    return Response(content, media_type=media_type, headers={
        "Content-Disposition": f'attachment; filename="{filename}"',
        "Content-Security-Policy": "default-src 'none'; style-src 'unsafe-inline'; "
                                   "script-src 'unsafe-inline'; img-src data:"})


@dataclass
class Served:
    """What the routes of one server share: its store, its planning processes,
    its limits, and the scenarios it parsed last (the 8 most recent)."""

    store: Store
    planners: Workers
    max_time_limit: float = MAX_TIME_LIMIT_S
    max_targets: int = MAX_SERVED_TARGETS
    scenarios: OrderedDict[str, Any] = field(default_factory=OrderedDict)
    basemap: str | None = None
    """The operator's MBTiles archive (``serve --basemap``), or None."""

    def scenario_obj(self, sid: str) -> Any:
        """The stored scenario ``sid``, parsed (404 when there is none)."""
        from earlybird.io.formats import scenario_from_dict

        if sid in self.scenarios:
            self.scenarios.move_to_end(sid)
            return self.scenarios[sid]
        body = self.store.scenario(sid)
        if body is None:
            raise ApiError(404, f"no scenario {short(sid)}")
        scenario = scenario_from_dict(body, source="scenario")
        self.scenarios[sid] = scenario
        while len(self.scenarios) > 8:
            self.scenarios.popitem(last=False)
        return scenario

    def with_plan(self, job_id: str) -> tuple[dict[str, Any], str, Any]:
        """A job that has a plan, its scenario's id and the scenario (parsed)."""
        job = _job_or_404(self.store, job_id)
        if job["plan"] is None:
            raise ApiError(409, f"job {job_id} has no plan yet ({job['status']})")
        sid = job["result_scenario_id"] or job["scenario_id"]
        return job, sid, self.scenario_obj(sid)


def served(request: Request) -> Served:
    """The server's :class:`Served` (a FastAPI dependency of every route)."""
    return request.app.state.served


ServedDep = Annotated[Served, Depends(served)]
"""A route's parameter ``s: ServedDep`` is the server's :class:`Served`."""
