"""The checks of what is read from input: numbers (finite, not a bool) and keys
(known, or refused with the nearest known name)."""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from typing import Any

from earlybird.errors import short

MAX_COORDINATE_M = 1e7
"""Largest planar coordinate accepted, in metres (10,000 km, a quarter of the
Earth's circumference). Beyond it a local plane means nothing, and leg
lengths lose the precision that improvement loops compare."""


def is_finite_number(value: object) -> bool:
    """An int or float (not a bool), finite."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def is_number(value: object) -> bool:
    """An int or float, not a bool (possibly infinite or NaN)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class InputWarning(UserWarning):
    """Input that was read, with something a user should know (an unknown key
    ignored): the command line prints it as one line."""


def check_keys(obj: object, known: Collection[str], where: str, *, strict: bool = False,
               unsupported: Mapping[str, str] | None = None, source: str = "") -> None:
    """Keys of ``obj`` (a mapping) that this version does not read.

    A key of ``unsupported`` (a key the formats define that this version
    cannot honour yet, with why) raises, and so does a misspelling of a known
    key (the nearest known name is named): dropping either would plan without
    what the user asked for (a safety margin, a limit). Other unknown keys
    raise when ``strict`` (settings, which only earlybird reads), else warn
    (:class:`InputWarning`, naming ``source``: scenario files may carry other
    tools' keys).

    Raises
    ------
    ValueError
        ``"{where}: unknown key 'max_gsd' (did you mean 'max_gsd_cm'?)"`` and the like.
    """
    import difflib
    import warnings

    if not isinstance(obj, Mapping):
        return
    for key in obj:
        if key in known:
            continue
        name = str(key)
        place = f"{where}.{name}" if where else name
        if unsupported and name in unsupported:
            raise ValueError(f"{place}: not supported by this version of earlybird "
                             f"({unsupported[name]}): refused rather than ignored")
        near = [k for k in map(str, known) if len(name) >= 4 and k.startswith(name)][:1] or (
            difflib.get_close_matches(name, [str(k) for k in known], n=1, cutoff=0.75))
        if near:
            raise ValueError(f"{place}: unknown key (did you mean {near[0]!r}?)")
        if strict:
            raise ValueError(f"{place}: unknown key (known: {', '.join(sorted(map(str, known)))})")
        warnings.warn(f"{source + ': ' if source else ''}{place}: unknown key, ignored",
                      InputWarning, stacklevel=2)


def is_lon_lat(lon: Any, lat: Any) -> bool:
    """Whether (lon, lat) are finite degrees in [-180, 180] x [-90, 90]."""
    return (is_finite_number(lon) and is_finite_number(lat) and -180 <= lon <= 180
            and -90 <= lat <= 90)


def parse_lon_lat(text: str) -> tuple[float, float]:
    """A map origin typed as ``LON,LAT`` in degrees (the command line's
    ``--origin``, the server's ``origin``, the page's box).

    Raises
    ------
    ValueError
        "expected LON,LAT in degrees, got ..." (the caller names the field).
    """
    parts = str(text).split(",")
    try:
        lon, lat = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"expected LON,LAT in degrees, got {short(text)}") from None
    if not is_lon_lat(lon, lat):
        raise ValueError(f"expected LON,LAT in degrees within [-180, 180] x [-90, 90], got "
                         f"{short(text)}")
    return lon, lat
