"""The ``earlybird`` command line: one module per command group
(:mod:`~earlybird.cli.planning`, :mod:`~earlybird.cli.outputs`,
:mod:`~earlybird.cli.mission`, :mod:`~earlybird.cli.logs`, :mod:`~earlybird.cli.experiment`,
:mod:`~earlybird.cli.serve`), what they share in :mod:`~earlybird.cli._common`.

Bad input ends with one line on stderr naming the file, field and value,
and exit code 2; a plan with violations makes ``check`` exit with 1.
A new command goes in the module of its group: its ``add_commands``
registers the parser, its ``COMMANDS`` the function that runs it.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from earlybird import __version__
from earlybird.cli import experiment, logs, mission, outputs, planning, serve
from earlybird.cli._common import EXIT_BAD_INPUT, _Parser
from earlybird.errors import InputError, one_line

GROUPS = (planning, outputs, mission, logs, experiment, serve)
COMMANDS = {name: run for group in GROUPS for name, run in group.COMMANDS.items()}


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="earlybird",
        description="Plan multi-round drone inspection flights that see targets early.",
    )
    parser.add_argument("--version", action="version", version=f"earlybird {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    for group in GROUPS:
        group.add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    code = _main(argv)
    if "earlybird.engines.highs" in sys.modules:
        from earlybird.engines.highs import abandoned

        if abandoned():  # a HiGHS thread that would not stop: end the process now
            import os

            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    return code


def _main(argv: Sequence[str] | None = None) -> int:
    started = time.perf_counter()  # --time-limit counts from here (imports: the reserve)
    args = _parser().parse_args(argv)
    args.started = started
    try:
        return COMMANDS[args.command](args)
    except InputError as exc:
        print(f"earlybird: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ImportError as exc:  # an optional dependency that is not installed
        print(f"earlybird: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a write that failed late (disk full, a folder made read-only)
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"earlybird: error: {one_line(where + (exc.strerror or str(exc)))}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("earlybird: interrupted", file=sys.stderr)
        return 130


def _broken_pipe() -> int:
    """Output piped into ``head`` and the like: stop quietly."""
    import os

    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
