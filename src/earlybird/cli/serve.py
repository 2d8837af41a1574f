"""``earlybird`` serve: the web planner."""

from __future__ import annotations

import argparse
from typing import Any

from earlybird.cli._common import (
    _seconds,
)


def add_commands(sub: Any) -> None:
    """Register this module's commands on the ``earlybird`` parser."""
    srv = sub.add_parser("serve", help="the web planner and HTTP API (needs earlybird[serve])")
    srv.add_argument("--host", default="127.0.0.1",
                     help="address to listen on (default 127.0.0.1: this machine only; any "
                          "other address requires the API token)")
    srv.add_argument("--port", type=int, default=8765)
    srv.add_argument("--data", metavar="DIR", default=None,
                     help="where scenarios, jobs and plans are kept (default "
                          "~/.local/share/earlybird/serve)")
    srv.add_argument("--workers", type=int, default=1, metavar="W",
                     help="planning processes (default 1; more requests wait in a queue)")
    srv.add_argument("--max-upload-mb", type=float, default=20.0, metavar="MB",
                     help="largest request body (default 20 MiB; larger ones get 413)")
    srv.add_argument("--token", action="store_true",
                     help="require the API token on 127.0.0.1 too")
    srv.add_argument("--allowed-host", action="append", default=[], metavar="NAME[:PORT]",
                     help="also answer requests for this Host (a name the server is reached "
                          "by, e.g. behind a proxy); others get 421 (repeatable)")
    srv.add_argument("--max-time-limit", type=_seconds, default=3600.0, metavar="S",
                     help="the longest a job may plan (default 3600 s; also for jobs that "
                          "set no time limit)")
    srv.add_argument("--max-targets", type=int, default=100_000, metavar="N",
                     help="the most targets a scenario may have, search-area points "
                          "included (default 100,000: a 10 km x 10 km area at 40 m)")
    srv.add_argument("--basemap", metavar="MBTILES", default=None,
                     help="an offline raster tile archive (MBTiles) the page draws under "
                          "the plan; no network")


def _cmd_serve(args: argparse.Namespace) -> int:
    from earlybird.serve import serve

    serve(host=args.host, port=args.port, data=args.data, workers=args.workers,
          max_upload_mb=args.max_upload_mb, token=True if args.token else None,
          allowed=args.allowed_host, max_time_limit=args.max_time_limit,
          max_targets=args.max_targets, basemap=args.basemap)
    return 0


COMMANDS = {"serve": _cmd_serve}
