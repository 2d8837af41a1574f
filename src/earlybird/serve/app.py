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
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor
from contextlib import asynccontextmanager, contextmanager
from importlib.resources import files
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from earlybird import __version__
from earlybird.errors import InputError, one_line, short
from earlybird.serve.pool import SHUTDOWN_GRACE_S, Workers
from earlybird.serve.routes import router
from earlybird.serve.security import BEARER, CSP, LOOPBACK_HOSTS, HostCheck, add_guard
from earlybird.serve.served import (
    MAX_SERVED_TARGETS,
    MAX_TIME_LIMIT_S,
    ApiError,
    Served,
)
from earlybird.serve.store import Store

STATIC = files("earlybird.serve") / "static"
MAX_UPLOAD_BYTES = 20 * 1024 * 1024
"""Request bodies above this size get 413 (``earlybird serve --max-upload-mb``)."""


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


def create_app(data: str | Path, *, workers: int = 1, token: str | None = None,
               max_upload_bytes: int = MAX_UPLOAD_BYTES,
               executor: Executor | None = None,
               allowed_hosts: Iterable[str] = LOOPBACK_HOSTS,
               max_time_limit: float = MAX_TIME_LIMIT_S,
               max_targets: int = MAX_SERVED_TARGETS,
               on_ready: Callable[[], None] | None = None,
               basemap: str | None = None) -> FastAPI:
    """The application, storing under ``data``.

    ``token``: required on every request when given; ``executor``: the job
    pool (default: ``workers`` spawned processes); ``allowed_hosts``: the
    ``Host`` headers answered (``name`` or ``name:port``; ``*`` any), others
    get 421 (DNS rebinding); ``max_time_limit``: the longest job a request
    may ask for, in seconds (also the limit of a job that asks for none);
    ``max_targets``: the most targets (search-area points included, counted
    from the areas before any is made) a scenario may have on this server;
    ``on_ready``: called once the workers are warm (the kernels loaded), as
    the server starts answering; ``basemap``: an MBTiles archive the page
    draws under the plan (the operator's file: no upload names one).
    """
    store = Store(data)
    hosts = HostCheck(allowed_hosts)
    planners = Workers(store, workers, executor)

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

    app.state.served = Served(store, planners, max_time_limit, max_targets, basemap=basemap)
    app.include_router(router)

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


def _too_large(limit: int) -> JSONResponse:
    return JSONResponse({"error": f"request body over {limit / 2**20:.3g} MiB "
                                  "(earlybird serve --max-upload-mb)"}, status_code=413,
                        headers={"X-Content-Type-Options": "nosniff",
                                 "Referrer-Policy": "no-referrer",
                                 "Content-Security-Policy": CSP})
