"""``earlybird serve``: a local, offline web planner with an HTTP API.

Needs the ``serve`` extra (``pip install 'earlybird[serve]'``: FastAPI and
uvicorn). :func:`create_app` builds the ASGI application
(:mod:`earlybird.serve.app`); :func:`serve` runs it as the command does.
"""

from __future__ import annotations

import ipaddress
import os
import secrets
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from earlybird.errors import InputError

__all__ = ["allowed_hosts", "create_app", "default_data_folder", "is_loopback",
           "load_or_create_token", "serve", "tighten_folder"]


def create_app(*args: Any, **kwargs: Any) -> Any:
    """See :func:`earlybird.serve.app.create_app`."""
    from earlybird.serve.app import create_app as make

    return make(*args, **kwargs)


def default_data_folder() -> Path:
    """``$XDG_DATA_HOME/earlybird/serve`` (``~/.local/share/earlybird/serve``)."""
    base = os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share"
    return Path(base) / "earlybird" / "serve"


def is_loopback(host: str) -> bool:
    """Whether ``host`` only listens on this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a name: treat as reachable from elsewhere


def load_or_create_token(folder: Path) -> tuple[str, bool]:
    """The API token stored in ``folder/token`` (mode 0600), created on first
    use; returns (token, created)."""
    path = folder / "token"
    if path.exists():
        if path.stat().st_mode & 0o077:
            raise InputError(f"{path}: the token file is readable by others; chmod 600 it")
        text = path.read_text().strip()
        if len(text) < 32:
            raise InputError(f"{path}: not a token (delete it to make a new one)")
        return text, False
    folder.mkdir(parents=True, exist_ok=True)
    token = secrets.token_urlsafe(32)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(token + "\n")
    return token, True


def allowed_hosts(host: str, port: int, extra: Iterable[str] = ()) -> list[str]:
    """The ``Host`` headers a server bound to ``host:port`` answers: the
    loopback names with its port, ``host`` itself, each of ``extra`` (``name``
    or ``name:port``); bound to every address (0.0.0.0, ::) with no ``extra``,
    any host (the token is required there)."""
    names = ["127.0.0.1", "localhost", "[::1]"]
    if host not in ("0.0.0.0", "::"):
        names.append(f"[{host}]" if ":" in host else host)
    hosts = [f"{name}:{port}" for name in names]
    if port == 80:
        hosts += names
    extra = list(extra)
    if host in ("0.0.0.0", "::") and not extra:
        return ["*"]
    return hosts + extra


def tighten_folder(folder: Path) -> str | None:
    """A data folder that others may enter or read becomes 0700 when it holds
    only the server's files; otherwise it is left as it is. Returns what to
    tell the user, or None."""
    mode = folder.stat().st_mode & 0o777
    if not mode & 0o077:
        return None
    ours = {"earlybird.sqlite", "earlybird.sqlite-wal", "earlybird.sqlite-shm", "token",
            "server.lock"}
    if {p.name for p in folder.iterdir()} <= ours:
        folder.chmod(0o700)
        return f"--data: {folder} was mode {mode:o}, now 700 (its plans show where people wait)"
    return (f"--data: {folder} is mode {mode:o} and holds other files: others may list it "
            "(the database and token are 0600; chmod 700 it, or give a folder of its own)")


def serve(host: str = "127.0.0.1", port: int = 8765, data: str | Path | None = None,
          workers: int = 1, max_upload_mb: float = 20.0, token: bool | None = None,
          allowed: Iterable[str] = (), max_time_limit: float = 3600.0,
          max_targets: int = 100_000, basemap: str | Path | None = None) -> None:
    """Run the web planner until Ctrl-C (the ``earlybird serve`` command)."""
    try:
        import uvicorn

        from earlybird.serve.app import create_app as make
    except ImportError as exc:
        raise InputError("earlybird serve needs the serve extra: pip install "
                         f"'earlybird[serve]' ({exc.name} is missing)") from None
    if not 1 <= port <= 65535:
        raise InputError(f"--port: must be in 1..65535, got {port}")
    if workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    cores = os.cpu_count() or 1
    if workers > 4 * cores:
        raise InputError(f"--workers: at most {4 * cores} on this machine ({cores} cores; each "
                         f"worker plans on one), got {workers}")
    if not max_upload_mb > 0:
        raise InputError(f"--max-upload-mb: must be > 0, got {max_upload_mb}")
    from earlybird.solvers.params import MAX_TIME_LIMIT_S

    if not 0 < max_time_limit <= MAX_TIME_LIMIT_S:
        raise InputError(f"--max-time-limit: must be in (0, {MAX_TIME_LIMIT_S:.0f}] s, got "
                         f"{max_time_limit:g}")
    from earlybird.model.limits import MAX_TARGETS

    if not 1 <= max_targets <= MAX_TARGETS:
        raise InputError(f"--max-targets: must be in 1..{MAX_TARGETS:,}, got {max_targets}")
    if basemap is not None:
        import sqlite3

        try:
            with sqlite3.connect(f"file:{os.fspath(basemap)}?mode=ro", uri=True) as con:
                con.execute("SELECT zoom_level FROM tiles LIMIT 1").fetchall()
        except sqlite3.Error as exc:
            raise InputError(f"--basemap: {basemap}: not an MBTiles archive ({exc})") from None
    hosts = allowed_hosts(host, port, allowed)
    folder = Path(data) if data is not None else default_data_folder()
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--data: {folder} is a file, not a folder")
    try:
        from earlybird.serve.store import Store

        Store(folder)  # made (0700) and writable, before anything is printed
        note = tighten_folder(folder)
    except OSError as exc:
        raise InputError(f"--data: cannot keep data in {folder}: "
                         f"{exc.strerror or exc}") from None
    if note:
        print(f"earlybird: {note}", file=sys.stderr, flush=True)
    from earlybird.serve.app import data_in_use

    if data_in_use(folder):
        raise InputError(f"--data: {folder} is in use by another earlybird serve (stop it, "
                         "or give another --data)")
    needs_token = token if token is not None else not is_loopback(host)
    secret = None
    if needs_token:
        secret, created = load_or_create_token(folder)
        if created:
            print(f"earlybird: API token (printed once; stored in {folder / 'token'}, mode "
                  f"0600):\n  {secret}", flush=True)
        else:
            print(f"earlybird: requests need the API token stored in {folder / 'token'}",
                  flush=True)
    everywhere = host in ("0.0.0.0", "::")
    shown = "127.0.0.1" if everywhere else f"[{host}]" if ":" in host else host
    address = f"http://{shown}:{port}/"

    def ready() -> None:
        print(f"earlybird: planner at {address}"
              + ("?token=<the token> (the page then keeps it in a cookie)" if secret else "")
              + (" and this machine's other addresses" if everywhere else "")
              + f"  (API docs at {address}docs; data in {folder}; {workers} planning worker"
              + ("s" if workers != 1 else "") + f"; jobs at most {max_time_limit:g} s; "
              "Ctrl-C stops)", flush=True)

    app = make(folder, workers=workers, token=secret,
               max_upload_bytes=int(max_upload_mb * 1024 * 1024), allowed_hosts=hosts,
               max_time_limit=max_time_limit, max_targets=max_targets,
               basemap=None if basemap is None else str(basemap))
    print(f"earlybird: starting {workers} planning worker" + ("s" if workers != 1 else "")
          + " (loading the compiled kernels)...", flush=True)
    class Server(uvicorn.Server):
        """Says "planner at" once the socket listens: the app's start-up (the
        workers warmed) runs first inside ``startup``, the binding after it."""

        async def startup(self, sockets: Any = None) -> None:
            await super().startup(sockets=sockets)
            if self.started:
                ready()

    Server(uvicorn.Config(app, host=host, port=port, log_level="warning")).run()
