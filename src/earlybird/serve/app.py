"""The web planner's HTTP API and page (``earlybird serve``).

An ASGI application (FastAPI): the page at ``/``, the API under ``/api``,
its OpenAPI description at ``/openapi.json`` and interactive docs at
``/docs`` (Swagger UI, vendored: nothing is fetched from the network).

Planning runs in a pool of worker processes (:mod:`earlybird.serve.worker`);
requests beyond the pool's size wait in its queue. Every scenario, job and
plan is stored in SQLite under the data folder (:mod:`earlybird.serve.store`),
so a restart loses nothing: finished jobs are listed again, and jobs that
were queued or running are marked interrupted and can be restarted.

Security (see ``docs/serve.md``): bound to 127.0.0.1 by default; with a
token (always when bound to another address) every request must carry it
(``Authorization: Bearer TOKEN``, or the cookie that ``/?token=TOKEN`` sets
for a browser), else 401; request bodies over the size limit get 413; every
input goes through the same validation as the command line and a bad one
gets a 4xx JSON ``{"error": "<the CLI's one-line message>"}``; ids are made
by the server and only compared with stored ones; no CORS headers are sent;
pages carry a Content-Security-Policy that allows only the server's own
scripts.
"""

from __future__ import annotations

import asyncio
import json
import math
import tempfile
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from contextlib import asynccontextmanager, contextmanager
from dataclasses import replace
from importlib.resources import files
from pathlib import Path
from typing import Any, Literal

from fastapi import Depends, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import StreamingResponse

from earlybird import __version__
from earlybird.errors import InputError, one_line, printable, short
from earlybird.serve.pool import SHUTDOWN_GRACE_S, Workers
from earlybird.serve.schemas import (
    CalibrateIn,
    JobIn,
    LogIn,
    LogsIn,
    ReplanIn,
    ScenarioIn,
    SpreadIn,
)
from earlybird.serve.security import BEARER, CSP, LOOPBACK_HOSTS, HostCheck, add_guard
from earlybird.serve.store import JobStatus, Store
from earlybird.validate import parse_lon_lat

STATIC = files("earlybird.serve") / "static"
MAX_UPLOAD_BYTES = 20 * 1024 * 1024
"""Request bodies above this size get 413 (``earlybird serve --max-upload-mb``)."""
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


# error bodies -------------------------------------------------------------
class ErrorOut(BaseModel):
    """Every refusal: the command line's one-line message."""

    error: str = Field(description="one line saying what is wrong (the field, the value)")


ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorOut, "description": text} for code, text in (
        (400, "bad input: a scenario, settings, events or job parameter the command line "
              "would refuse"),
        (401, "a token server: no or a wrong token"),
        (403, "a state-changing request from another site (Origin)"),
        (404, "no such scenario or job"),
        (409, "the job is not in a state that allows this"),
        (413, "the request body is over --max-upload-mb"),
        (421, "a Host this server does not answer (DNS rebinding)"),
        (422, "a body that is not JSON or does not have the documented shape"))}
"""The error responses every endpoint documents (all ``{"error": ...}``)."""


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


def _shown(exc: Exception, shown: dict[str, str]) -> str:
    """The error in one line, the server's temporary paths replaced by the uploads' labels."""
    message = str(exc)
    for path, label in shown.items():
        message = message.replace(path, label)
    return one_line(message)


def create_app(data: str | Path, *, workers: int = 1, token: str | None = None,
               max_upload_bytes: int = MAX_UPLOAD_BYTES,
               executor: Executor | None = None,
               allowed_hosts: Iterable[str] = LOOPBACK_HOSTS,
               max_time_limit: float = MAX_TIME_LIMIT_S,
               max_targets: int = MAX_SERVED_TARGETS,
               on_ready: Callable[[], None] | None = None) -> FastAPI:
    """The application, storing under ``data``.

    ``token``: required on every request when given; ``executor``: the job
    pool (default: ``workers`` spawned processes); ``allowed_hosts``: the
    ``Host`` headers answered (``name`` or ``name:port``; ``*`` any), others
    get 421 (DNS rebinding); ``max_time_limit``: the longest job a request
    may ask for, in seconds (also the limit of a job that asks for none);
    ``max_targets``: the most targets (search-area points included, counted
    from the areas before any is made) a scenario may have on this server;
    ``on_ready``: called once the workers are warm (the kernels loaded), as
    the server starts answering.
    """
    store = Store(data)
    hosts = HostCheck(allowed_hosts)
    planners = Workers(store, workers, executor)
    scenarios: OrderedDict[str, Any] = OrderedDict()  # parsed, most recent last

    def scenario_obj(sid: str) -> Any:
        from earlybird.io.formats import scenario_from_dict

        if sid in scenarios:
            scenarios.move_to_end(sid)
            return scenarios[sid]
        body = store.scenario(sid)
        if body is None:
            raise ApiError(404, f"no scenario {short(sid)}")
        scenario = scenario_from_dict(body, source="scenario")
        scenarios[sid] = scenario
        while len(scenarios) > 8:
            scenarios.popitem(last=False)
        return scenario

    def with_plan(job_id: str) -> tuple[dict[str, Any], str, Any]:
        """A job that has a plan, its scenario's id and the scenario (parsed)."""
        job = _job_or_404(store, job_id)
        if job["plan"] is None:
            raise ApiError(409, f"job {job_id} has no plan yet ({job['status']})")
        sid = job["result_scenario_id"] or job["scenario_id"]
        return job, sid, scenario_obj(sid)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> Any:
        with _data_lock(store.folder):  # one server per data folder
            store.interrupt_unfinished()
            planners.open()
            if planners.own:
                await asyncio.to_thread(planners.wait_warm)
            if on_ready is not None:
                on_ready()
            try:
                yield
            finally:
                await asyncio.to_thread(planners.close, SHUTDOWN_GRACE_S)
                store.interrupt_unfinished()

    app = FastAPI(title="earlybird", version=__version__, lifespan=lifespan, docs_url=None,
                  redoc_url=None, responses=ERRORS,
                  dependencies=[Depends(BEARER)] if token is not None else [],
                  description="Plan multi-round drone inspection flights that see targets "
                              "early: create a scenario, start a planning job, follow it, "
                              "download its missions, replan between rounds.")

    # errors: always {"error": "<one line>"} --------------------------------
    @app.exception_handler(ApiError)
    async def _api_error(request: Request, exc: ApiError) -> JSONResponse:
        return JSONResponse({"error": exc.message}, status_code=exc.status)

    @app.exception_handler(InputError)
    async def _input_error(request: Request, exc: InputError) -> JSONResponse:
        return JSONResponse({"error": one_line(str(exc))}, status_code=400)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        first = exc.errors()[0] if exc.errors() else {}
        if first.get("type") == "json_invalid":
            reason = (first.get("ctx") or {}).get("error", "")
            return JSONResponse({"error": one_line(f"body: not valid JSON ({reason})")},
                                status_code=422)
        where = ".".join(str(p) for p in first.get("loc", ()) if p != "body") or "body"
        value = first.get("input")
        message = f"{where}: {first.get('msg', 'invalid')}"
        if value is not None and not isinstance(value, dict | list):
            message += f", got {short(value)}"
        return JSONResponse({"error": one_line(message)}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return JSONResponse({"error": str(exc.detail)}, status_code=exc.status_code)

    # middleware: size limit (outermost of ours), host, origin, token, headers --
    app.add_middleware(_BodyLimit, limit=max_upload_bytes)
    add_guard(app, hosts, token)

    # the page and the docs ---------------------------------------------------
    @app.get("/", include_in_schema=False)
    def page() -> HTMLResponse:
        return HTMLResponse((STATIC / "index.html").read_text(encoding="utf-8"))

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return HTMLResponse((STATIC / "docs.html").read_text(encoding="utf-8"))

    app.mount("/static", StaticFiles(directory=str(STATIC)), name="static")

    # the API -----------------------------------------------------------------
    @app.get("/api/health", tags=["server"])
    def health() -> dict[str, Any]:
        """The server is up; its version and the solvers it offers."""
        from earlybird.colours import DRONE_COLOURS
        from earlybird.solvers import SOLVERS

        return {"ok": True, "version": __version__, "solvers": sorted(SOLVERS),
                "colours": list(DRONE_COLOURS)}

    @app.post("/api/scenarios", status_code=201, tags=["scenarios"])
    async def create_scenario(body: ScenarioIn) -> dict[str, Any]:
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
                    planners.parser(), _parse_scenario, request, max_targets)
            except BrokenProcessPool:  # the parser died (out of memory?): a new one next time
                planners.forget_parser()
                raise ApiError(500, "internal error: the scenario parser stopped (out of "
                                    "memory?); try again, or a smaller scenario") from None
        else:
            normalised, summary = await asyncio.to_thread(_parse_scenario, request,
                                                          max_targets)
        sid = store.add_scenario(normalised)
        return {"id": sid, "scenario": normalised, "summary": summary}

    @app.get("/api/scenarios/{scenario_id}", tags=["scenarios"])
    def get_scenario(scenario_id: str) -> dict[str, Any]:
        """The stored scenario (earlybird.scenario/1)."""
        body = store.scenario(scenario_id)
        if body is None:
            raise ApiError(404, f"no scenario {short(scenario_id)}")
        return body

    @app.post("/api/jobs", status_code=202, tags=["jobs"])
    def create_job(body: JobIn) -> dict[str, Any]:
        """Queue a planning job for a stored scenario; follow it with
        ``GET /api/jobs/{id}`` or ``/api/jobs/{id}/events``."""
        scenario_obj(body.scenario_id)
        params = _job_params(body.method, body.time_limit, body.seed, body.reserve,
                             max_time_limit)
        jid = store.add_job(body.scenario_id, "plan", params)
        planners.submit(jid)
        return {"id": jid, "status": JobStatus.QUEUED}

    @app.get("/api/jobs", tags=["jobs"])
    def list_jobs() -> list[dict[str, Any]]:
        """Every job, newest first (without plans)."""
        return [_public(job, with_plan=False) for job in store.jobs()]

    @app.get("/api/jobs/{job_id}", tags=["jobs"])
    def get_job(job_id: str) -> dict[str, Any]:
        """A job: status, live progress (incumbent W(N), elapsed seconds), and
        once done its plan (earlybird.plan/1) and summary."""
        return _public(_job_or_404(store, job_id), with_plan=True)

    @app.get("/api/jobs/{job_id}/events", tags=["jobs"])
    async def job_events(job_id: str) -> StreamingResponse:
        """Server-sent events: the job's status and progress as they change,
        until it ends."""
        _job_or_404(store, job_id)

        async def stream() -> Any:
            last = None
            while True:
                job = await asyncio.to_thread(store.job, job_id)
                if job is None:
                    return
                now = {"status": job["status"], "progress": job["progress"],
                       "error": job["error"]}
                if now != last:
                    yield f"data: {json.dumps(now)}\n\n"
                    last = now
                if job["status"] in TERMINAL:
                    return
                await asyncio.sleep(0.25)

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-store"})

    @app.post("/api/jobs/{job_id}/cancel", status_code=202, tags=["jobs"])
    def cancel_job(job_id: str) -> dict[str, Any]:
        """Ask a queued or running job to stop; a running one keeps its best
        plan so far (status cancelled)."""
        job = _job_or_404(store, job_id)
        if job["status"] in TERMINAL:
            raise ApiError(409, f"job {job_id} is {job['status']} already")
        store.update(job_id, cancel=1)
        return {"id": job_id, "status": "cancelling"}

    @app.post("/api/jobs/{job_id}/restart", status_code=202, tags=["jobs"])
    def restart_job(job_id: str) -> dict[str, Any]:
        """Queue an interrupted, failed or cancelled job again, with its inputs."""
        job = _job_or_404(store, job_id)
        if not store.requeue(job_id):
            raise ApiError(409, f"job {job_id} is {job['status']}: only interrupted, failed "
                                "or cancelled jobs restart")
        planners.submit(job_id)
        return {"id": job_id, "status": JobStatus.QUEUED}

    @app.post("/api/jobs/{job_id}/replan", status_code=202, tags=["jobs"])
    def replan_job(job_id: str, body: ReplanIn) -> dict[str, Any]:
        """Apply an earlybird.events/1 document after a round of this job's
        plan and plan the rounds left (as ``earlybird replan``): a new job,
        whose result has its own scenario (``result_scenario_id``)."""
        from earlybird.io.formats import plan_from_dict
        from earlybird.operations.replan import apply_events, events_from_dict

        job = _job_or_404(store, job_id)
        if job["status"] not in (JobStatus.DONE, JobStatus.CANCELLED) or job["plan"] is None:
            raise ApiError(409, f"job {job_id} has no plan to replan ({job['status']})")
        sid = job["result_scenario_id"] or job["scenario_id"]
        scenario = scenario_obj(sid)
        if body.scenario is not None:  # edited: same targets, new airspace or drones
            from earlybird.io.formats import scenario_from_dict, scenario_to_dict

            edited = scenario_from_dict(body.scenario, source="scenario")
            if [t.id for t in edited.targets] != [t.id for t in scenario.targets]:
                raise ApiError(400, "scenario: the edited scenario must keep the plan's targets "
                                    "(add or cancel targets with events)")
            sid = store.add_scenario(scenario_to_dict(edited))
            scenario = scenario_obj(sid)
        plan = plan_from_dict(job["plan"], scenario, source="plan")
        events = events_from_dict(body.events, source="events")
        try:  # the events checked now: a bad one is this request's 400
            apply_events(scenario, plan, events)
        except ValueError as exc:
            raise ApiError(400, one_line(f"replan: {exc}")) from None
        params = _job_params(body.method, body.time_limit, body.seed, body.reserve,
                             max_time_limit)
        if body.stable:
            from earlybird.operations.replan import default_stability_penalty

            params["stable"] = default_stability_penalty(scenario, events.after_round)
        jid = store.add_job(sid, "replan", params, parent=job_id, events=body.events)
        planners.submit(jid)
        return {"id": jid, "status": JobStatus.QUEUED}

    @app.post("/api/jobs/{job_id}/events-from-logs", tags=["jobs"])
    def events_from_job_logs(job_id: str, body: LogsIn) -> dict[str, Any]:
        """A round's flight logs (one per drone, base64) to the
        earlybird.events/1 document of that round, as ``earlybird events
        --from-log``: what was really inspected, lost drones, energy used.
        Give it to ``/replan``. ``measured_wind`` (not part of the events
        document; null when no log estimates the wind): what the logs measured
        in the air, for a ``wind`` event of the rounds left. Needs earlybird[logs]."""
        import tempfile

        from earlybird.io.formats import plan_from_dict
        from earlybird.operations.from_logs import round_events

        job = _job_or_404(store, job_id)
        if job["plan"] is None:
            raise ApiError(409, f"job {job_id} has no plan ({job['status']})")
        scenario = scenario_obj(job["result_scenario_id"] or job["scenario_id"])
        plan = plan_from_dict(job["plan"], scenario, source="plan")
        with tempfile.TemporaryDirectory(prefix="earlybird-logs-") as tmp:
            paths, shown = _written_logs(body.logs, tmp)
            named = {path: item.drone for path, item in zip(paths, body.logs, strict=True)
                     if item.drone is not None}
            try:
                found = round_events(scenario, plan, paths, body.round, named=named,
                                     inspect_radius=body.inspect_radius,
                                     home_radius=body.home_radius, wind=body.wind,
                                     wind_error_mps=body.wind_error_mps,
                                     energy_units=body.energy_units)
            except (InputError, ValueError) as exc:
                raise ApiError(400, _shown(exc, shown)) from None
        doc, measured = found.events, found.measured
        doc["notes"] = [_shown(InputError(note), shown) for note in found.notes]
        doc["measured_wind"] = None if measured is None else {
            "speed_mps": measured.wind.speed_mps, "from_deg": measured.wind.from_deg,
            "p90_mps": measured.p90_mps, "seconds": measured.seconds, "text": measured.text()}
        return doc

    @app.post("/api/calibrate", tags=["scenarios"])
    def calibrate_from_logs(body: CalibrateIn) -> dict[str, Any]:
        """Flight logs (base64) to an energy profile, as ``earlybird calibrate
        --json``: the linear and rotary-wing models fitted to the logged
        power, their R^2 and leave-one-flight-out errors, and the battery
        capacity a log states (``battery``, in ``units``; null where none
        does). Its ``linear`` and ``rotary_wing`` objects are scenario energy
        models; batteries must then be in the same units. Needs earlybird[logs]."""
        import tempfile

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

    @app.post("/api/wind/spread", tags=["scenarios"])
    def wind_spread(body: SpreadIn) -> dict[str, Any]:
        """The ensemble members a forecast error adds around a nominal wind
        (``RoundWind.spread``, as ``generate --wind-error-mps``): the page adds
        these, so that there is one definition of them."""
        from earlybird.model.wind import RoundWind, WindVector

        made = RoundWind(WindVector(body.speed_mps, body.from_deg)).spread(body.error_mps)
        return {"members": [m.to_dict() for m in made.ensemble]}

    @app.get("/api/jobs/{job_id}/flights", tags=["results"])
    def job_flights(job_id: str) -> dict[str, Any]:
        """Each flight of the job's plan: drone, round, targets, the polyline
        it flies in scenario metres (corners around no-fly zones included),
        take-off and landing times and energy; for the map and the timeline."""
        from earlybird.io.formats import plan_from_dict
        from earlybird.model.timeline import flight_times

        job, sid, scenario = with_plan(job_id)
        plan = plan_from_dict(job["plan"], scenario, source="plan")
        flights = []
        for f in flight_times(scenario, plan):
            depot = scenario.depot_node(f.drone)
            line = scenario.legs.polyline([depot, *f.targets, depot])
            flights.append({"drone": scenario.drones[f.drone].id, "round": f.round,
                            "targets": [scenario.targets[i].id for i in f.targets],
                            "takeoff_s": f.takeoff_s, "landing_s": f.landing_s,
                            "energy": f.energy, "arrival_s": list(f.arrival_s),
                            "polyline": [[round(float(x), 2), round(float(y), 2)]
                                         for x, y in line]})
        return {"scenario_id": sid, "fixed_rounds": plan.fixed_rounds, "flights": flights}

    @app.get("/api/jobs/{job_id}/download/{name}", tags=["results"])
    def download(job_id: str,
                 name: Literal["plan.json", "scenario.json", "missions.zip", "report.html",
                               "plan.geojson", "plan.kml"],
                 origin: str | None = Query(
                     None, description="LON,LAT: the map origin for a scenario in metres "
                                       "that has none (map downloads need one)")) -> Response:
        """The plan, its scenario, the missions (a zip of QGC ``.plan`` and WPL
        files per drone and round still to fly, KML, GeoJSON, the plan and
        the scenario), or the HTML report."""
        from earlybird.io.formats import plan_from_dict, scenario_to_dict

        job, sid, scenario = with_plan(job_id)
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

    return app


class _BodyLimit:
    """413 for a request body over ``limit`` bytes: by its Content-Length at
    once, or, for a body sent in chunks, as soon as the chunks pass it (the
    body is read here first, then handed on whole)."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None:
            if not length.isdigit() or int(length) > self.limit:
                return await _too_large(self.limit)(scope, receive, send)
            return await self.app(scope, receive, send)  # the server enforces the length
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                break  # the client left
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            if size > self.limit:
                return await _too_large(self.limit)(scope, receive, send)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        sent = False

        async def replay() -> Any:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


def _parse_origin(text: str) -> tuple[float, float]:
    try:
        return parse_lon_lat(text)
    except ValueError as exc:
        raise ApiError(400, f"origin: {exc}") from None


@contextmanager
def _data_lock(folder: Path) -> Iterator[None]:
    """An exclusive lock on ``folder/server.lock`` while a server runs: a second
    server on the same data would race with the first over its jobs."""
    import fcntl
    import os

    fd = os.open(folder / "server.lock", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"--data: {folder} is in use by another earlybird serve "
                             "(stop it, or give another --data)") from None
        yield
    finally:
        os.close(fd)


def data_in_use(folder: Path) -> bool:
    """Whether a running server holds ``folder``'s lock (:func:`_data_lock`)."""
    try:
        with _data_lock(folder):
            return False
    except InputError:
        return True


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
        scenario = scenario_from_geojson(data, "scenario", conf | (settings or {}))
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


def _too_large(limit: int) -> JSONResponse:
    return JSONResponse({"error": f"request body over {limit / 2**20:.3g} MiB "
                                  "(earlybird serve --max-upload-mb)"}, status_code=413,
                        headers={"X-Content-Type-Options": "nosniff",
                                 "Referrer-Policy": "no-referrer",
                                 "Content-Security-Policy": CSP})
