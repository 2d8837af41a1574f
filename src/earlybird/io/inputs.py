"""Reading input files the same way everywhere: size, encoding, nesting.

Every file the command line reads (scenarios, plans, GeoJSON, settings,
events, faults, TOP instances, experiment definitions) comes through
:func:`read_bytes`, so each gets the same one-line errors and limits:

- ``-`` is standard input, and a pipe (``<(cat f.json)``, ``/dev/stdin``)
  is read once and remembered, so a reader that first looks at a file's
  head (GeoJSON or not?) and then parses it sees the same bytes;
- a file over :data:`MAX_INPUT_BYTES` is refused without being read whole;
- text must be UTF-8;
- JSON and TOML may nest at most :data:`MAX_DEPTH` deep (no input format
  needs more; deeper ones would exhaust the interpreter's stack).
"""

from __future__ import annotations

import json
import os
import stat
import sys
import tomllib
from pathlib import Path
from typing import Any

from earlybird.errors import InputError

MAX_INPUT_BYTES = 512 * 2**20
"""The largest input file read (512 MiB: a scenario of millions of targets)."""
MAX_DEPTH = 64
"""The deepest nesting of arrays and objects accepted in JSON and TOML."""

_PIPED: dict[str, bytes] = {}


def _name(path: str | os.PathLike[str]) -> str:
    return "<stdin>" if str(path) == "-" else str(path)


def read_bytes(path: str | os.PathLike[str]) -> bytes:
    """The bytes of ``path`` (``-``: standard input), at most :data:`MAX_INPUT_BYTES`."""
    key = str(path)
    if key in _PIPED:
        return _PIPED[key]
    source = _name(path)
    try:
        if key == "-":
            handle = sys.stdin.buffer
            piped = True
        else:
            handle = open(path, "rb")  # noqa: SIM115 - closed below
            piped = not stat.S_ISREG(os.fstat(handle.fileno()).st_mode)
        try:
            if not piped and os.fstat(handle.fileno()).st_size > MAX_INPUT_BYTES:
                raise InputError(f"{source}: over {MAX_INPUT_BYTES // 2**20} MiB: too large "
                                 "to read")
            data = handle.read(MAX_INPUT_BYTES + 1)
        finally:
            if key != "-":
                handle.close()
    except FileNotFoundError:
        raise InputError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a folder, not a file") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read ({exc.strerror or exc})") from None
    if len(data) > MAX_INPUT_BYTES:
        raise InputError(f"{source}: over {MAX_INPUT_BYTES // 2**20} MiB: too large to read")
    if piped:
        _PIPED[key] = data
    return data


def read_text(path: str | os.PathLike[str], kind: str = "text") -> str:
    """The UTF-8 text of ``path``; ``kind`` names the format in the error."""
    data = read_bytes(path)
    try:
        return data.decode("utf-8").removeprefix("\ufeff")  # an editor's byte-order mark
    except UnicodeDecodeError as exc:
        raise InputError(f"{_name(path)}: not UTF-8 text (byte {exc.start}: {exc.reason}); "
                         f"{kind} files must be UTF-8") from None


def head(path: str | os.PathLike[str], size: int = 4096) -> str:
    """The first ``size`` bytes of a file as text, '' when it cannot be read
    (the reader proper then says why). A regular file is read that far only;
    a pipe is read whole once (:func:`read_bytes` keeps it for the reader)."""
    try:
        if str(path) != "-" and str(path) not in _PIPED and Path(path).is_file():
            with open(path, "rb") as handle:
                return handle.read(size).decode("utf-8", "replace")
        return read_bytes(path)[:size].decode("utf-8", "replace")
    except (InputError, OSError):
        return ""


def parse_json(text: str, source: str, kind: str = "JSON") -> Any:
    """JSON text parsed, with one-line errors and the nesting limit."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: not valid {kind} (line {exc.lineno}, column {exc.colno}: "
                         f"{exc.msg})") from None
    except RecursionError:
        raise InputError(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    check_depth(data, source)
    return data


def load_json(path: str | os.PathLike[str], kind: str = "JSON") -> Any:
    """A JSON file (``-``: standard input), as :func:`parse_json`."""
    return parse_json(read_text(path, kind), _name(path), kind)


def load_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A TOML file, with one-line errors and the nesting limit."""
    return parse_toml(read_text(path, "TOML"), _name(path))


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """TOML text parsed, with one-line errors and the nesting limit."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:
        raise InputError(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    check_depth(data, source)
    return data


def check_depth(data: Any, source: str, limit: int = MAX_DEPTH) -> None:
    """Refuse arrays and objects nested deeper than ``limit`` (iteratively:
    the check itself cannot overflow the stack)."""
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict):
            children: Any = value.values()
        elif isinstance(value, list):
            children = value
        else:
            continue
        if depth > limit:
            raise InputError(f"{source}: nested deeper than {limit} levels")
        stack.extend((child, depth + 1) for child in children
                     if isinstance(child, dict | list))


