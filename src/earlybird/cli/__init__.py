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
import atexit
import os
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from typing import NoReturn

from earlybird import __version__
from earlybird.cli import experiment, logs, mission, outputs, planning, serve
from earlybird.cli._common import EXIT_BAD_INPUT, _Parser
from earlybird.errors import InputError, one_line
from earlybird.stopping import Stopped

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
    """Run one command in this process and return its exit code."""
    code = _main(argv)
    if "earlybird.engines.highs" in sys.modules:
        from earlybird.engines.highs import abandoned

        if abandoned():  # a HiGHS thread that would not stop: end the process now
            _exit(code)
    return code


def run() -> NoReturn:
    """The ``earlybird`` program: :func:`main`, then the process ends.

    A finished command has flushed and closed what it wrote, so the
    interpreter's teardown (freeing every module, numba's type system among
    them, one object at a time) only costs time: about 0.15 s of a 0.9 s
    ``replan``. When no other thread is left to join, the process runs its
    ``atexit`` handlers, flushes standard output and error and ends there;
    otherwise it exits the usual way.
    """
    code = main()
    others = [t for t in threading.enumerate()
              if t is not threading.main_thread() and not t.daemon and t.is_alive()]
    if others:
        sys.exit(code)
    atexit._run_exitfuncs()
    _exit(code)


def _exit(code: int) -> NoReturn:
    """Flush standard output and error, then end the process with ``code``."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away: what it missed is not an error
        pass
    except OSError:  # a full disk behind a redirection: the output is incomplete
        code = code or EXIT_BAD_INPUT
    try:
        sys.stderr.flush()
    except OSError:
        pass
    os._exit(code)


def _warning(message: object, category: type[Warning], filename: str, lineno: int,
             file: object = None, line: object = None) -> None:
    """A warning as one line (no source file and line: users did not write them)."""
    print(f"earlybird: warning: {one_line(str(message))}", file=sys.stderr)


def _main(argv: Sequence[str] | None = None) -> int:
    started = time.perf_counter()  # --time-limit counts from here (imports: the reserve)
    args = _parser().parse_args(argv)
    args.started = started
    with warnings.catch_warnings():
        warnings.showwarning = _warning
        return _run(args)


def _run(args: argparse.Namespace) -> int:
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
    except Stopped as stop:  # a phase with nothing to show yet: no output written
        spent = time.perf_counter() - args.started
        if stop.by_user:
            print(f"earlybird: interrupted (Ctrl-C) while {stop.what} ({100 * stop.done:.0f} % "
                  f"done after {spent:.1f} s): nothing written", file=sys.stderr)
            return 130
        need = f"; it needs about {spent / stop.done:.0f} s" if stop.done > 0.05 else ""
        print(f"earlybird: error: --time-limit: the time ran out while {stop.what} "
              f"({100 * stop.done:.0f} % done after {spent:.1f} s), before any plan{need}: "
              "nothing written", file=sys.stderr)
        return EXIT_BAD_INPUT


def _broken_pipe() -> int:
    """Output piped into ``head`` and the like: stop quietly."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
