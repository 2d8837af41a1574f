"""``earlybird serve``: a local, offline web planner with an HTTP API.

Needs the ``serve`` extra (``pip install 'earlybird[serve]'``: FastAPI and
uvicorn). :func:`create_app` builds the ASGI application
(:mod:`earlybird.serve.app`); :func:`serve` runs it as the command does.
"""

from __future__ import annotations

import ipaddress
import os
import secrets
from pathlib import Path
from typing import Any

from earlybird.errors import InputError

__all__ = ["create_app", "default_data_folder", "is_loopback", "load_or_create_token", "serve"]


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


def serve(host: str = "127.0.0.1", port: int = 8765, data: str | Path | None = None,
          workers: int = 1, max_upload_mb: float = 20.0, token: bool | None = None) -> None:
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
    if not max_upload_mb > 0:
        raise InputError(f"--max-upload-mb: must be > 0, got {max_upload_mb}")
    folder = Path(data) if data is not None else default_data_folder()
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--data: {folder} is a file, not a folder")
    try:
        from earlybird.serve.store import Store

        Store(folder)  # made (0700) and writable, before anything is printed
    except OSError as exc:
        raise InputError(f"--data: cannot keep data in {folder}: "
                         f"{exc.strerror or exc}") from None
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
    app = make(folder, workers=workers, token=secret,
               max_upload_bytes=int(max_upload_mb * 1024 * 1024))
    everywhere = host in ("0.0.0.0", "::")
    shown = "127.0.0.1" if everywhere else f"[{host}]" if ":" in host else host
    address = f"http://{shown}:{port}/"
    print(f"earlybird: planner at {address}"
          + ("?token=<the token> (the page then keeps it in a cookie)" if secret else "")
          + (" and this machine's other addresses" if everywhere else "")
          + f"  (API docs at {address}docs; data in {folder}; {workers} planning worker"
          + ("s" if workers != 1 else "") + "; Ctrl-C stops)", flush=True)
    uvicorn.run(app, host=host, port=port, log_level="warning")
