"""What the web planner lets in: the ``Host`` header (DNS rebinding), the
``Origin`` of unsafe requests (cross-site requests), the bearer token (in the
``Authorization`` header or the page's cookie), and the headers every
response carries (CSP, nosniff, no referrer).

Starlette's ``TrustedHostMiddleware`` is not used for the Host check: it
drops the port by splitting at the first colon, so ``[::1]:8765`` (IPv6
loopback) would be refused and ``name:port`` entries could not be told
apart; :class:`HostCheck` parses both forms. The token is documented in
OpenAPI through FastAPI's :class:`~fastapi.security.HTTPBearer`
(:data:`BEARER`, which refuses nothing itself: the guard also takes the
cookie the page's ``/?token=`` visit sets).
"""

from __future__ import annotations

import secrets
from collections.abc import Iterable
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, RedirectResponse, Response
from fastapi.security import HTTPBearer

from earlybird.errors import InputError, short

COOKIE = "earlybird_token"
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
"""The ``Host`` headers a server answers by default (any port)."""
UNSAFE_METHODS = ("POST", "PUT", "PATCH", "DELETE")
CSP = ("default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
       "script-src 'self'; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; "
       "form-action 'self'")
BEARER = HTTPBearer(auto_error=False, description="the token `earlybird serve` printed (or "
                    "the cookie its `/?token=` link sets)")
"""The token's OpenAPI security scheme (it refuses nothing: :func:`add_guard` does)."""


def same_secret(given: str, token: str) -> bool:
    """A constant-time comparison that takes any text (non-ASCII: just wrong)."""
    return secrets.compare_digest(given.encode("utf-8", "replace"), token.encode())


def split_host(text: str) -> tuple[str, int | None] | None:
    """``name``, ``name:port``, ``[v6]`` or ``[v6]:port`` -> (name, port);
    None when it is none of these."""
    text = text.strip().lower()
    if text.startswith("["):
        end = text.find("]")
        if end < 0:
            return None
        name, rest = text[1:end], text[end + 1:]
        if rest and not rest.startswith(":"):
            return None
        port_text = rest[1:] if rest else None
    elif text.count(":") > 1:  # a bare IPv6 address (as --allowed-host may give it)
        name, port_text = text, None
    else:
        name, _, port_text = text.partition(":")
        port_text = port_text or None
    if port_text is not None and not (port_text.isdigit() and len(port_text) <= 5):
        return None
    return name.rstrip("."), None if port_text is None else int(port_text)


class HostCheck:
    """The ``Host`` headers a server answers: ``name`` (any port), ``name:port``,
    or ``*`` (any host: for a server that requires its token anyway)."""

    def __init__(self, allowed: Iterable[str]) -> None:
        self.any = False
        self.allowed: set[tuple[str, int | None]] = set()
        for entry in allowed:
            if entry == "*":
                self.any = True
                continue
            parsed = split_host(entry)
            if parsed is None or not parsed[0]:
                raise InputError(f"--allowed-host: not a host name or address, got "
                                 f"{short(entry)}")
            self.allowed.add(parsed)

    def allows(self, host: str) -> bool:
        if self.any:
            return True
        parsed = split_host(host)
        if parsed is None:
            return False
        return parsed in self.allowed or (parsed[0], None) in self.allowed

    def same_origin(self, origin: str, host: str) -> bool:
        """An ``Origin`` header naming this very server (the page's own requests)."""
        scheme, sep, rest = origin.partition("://")
        return bool(sep) and scheme in ("http", "https") and rest.lower() == host.lower()




def add_guard(app: FastAPI, hosts: HostCheck, token: str | None) -> None:
    """Check every request's host, origin and token before the routes see it,
    and set the security headers on every response, refusals included."""

    @app.middleware("http")
    async def _guard(request: Request, call_next: Any) -> Response:
        response = await _checked(request, call_next)
        # every response, the guards' refusals included, carries the same headers
        response.headers["X-Content-Type-Options"] = "nosniff"
        response.headers["Referrer-Policy"] = "no-referrer"
        response.headers.setdefault("Content-Security-Policy", CSP)
        return response

    async def _checked(request: Request, call_next: Any) -> Response:
        host = request.headers.get("host", "")
        if not hosts.allows(host):  # a page elsewhere reaching us by DNS rebinding
            return JSONResponse({"error": f"host {short(host)} is not served here (earlybird "
                                 "serve --allowed-host NAME to add it)"}, status_code=421)
        origin = request.headers.get("origin")
        if request.method in UNSAFE_METHODS and origin is not None \
                and not hosts.same_origin(origin, host):
            return JSONResponse({"error": f"origin {short(origin)}: cross-site requests are "
                                 "refused"}, status_code=403)
        if token is not None:
            given = request.query_params.get("token")
            if request.url.path == "/" and given is not None:
                if not same_secret(given, token):
                    return JSONResponse({"error": "bad token"}, status_code=401)
                response: Response = RedirectResponse("/", status_code=303)
                response.set_cookie(COOKIE, token, httponly=True, samesite="strict")
                return response
            header = request.headers.get("authorization", "")
            offered = header[7:] if header.lower().startswith("bearer ") else \
                request.cookies.get(COOKIE, "")
            if not same_secret(offered, token):
                return JSONResponse({"error": "a bearer token is required (Authorization: "
                                     "Bearer TOKEN; earlybird serve printed it)"},
                                    status_code=401, headers={"WWW-Authenticate": "Bearer"})
        return await call_next(request)
