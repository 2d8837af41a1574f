"""The ``wind`` object of a scenario file (``formats.md``, "Optional keys:
wind"), read and checked into :class:`~earlybird.model.wind.Wind`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from earlybird.errors import short
from earlybird.model.wind import MAX_ENSEMBLE, MAX_WIND_MPS, RoundWind, Wind, WindVector
from earlybird.validate import is_finite_number as _finite


def _vector(data: Any, where: str) -> WindVector:
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected an object {{speed_mps, from_deg}}, got {short(data)}")
    unknown = set(data) - {"speed_mps", "from_deg", "ensemble", "by_round"}
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} "
                         "(known: speed_mps, from_deg, ensemble, by_round)")
    speed = data.get("speed_mps", 0.0)
    if not _finite(speed) or not 0 <= speed <= MAX_WIND_MPS:
        raise ValueError(f"{where}.speed_mps: must be a number in [0, {MAX_WIND_MPS:g}] m/s, "
                         f"got {short(speed)}")
    if "from_deg" not in data and speed > 0:
        raise ValueError(f"{where}.from_deg: missing (the direction the wind blows from, "
                         "degrees clockwise from north)")
    direction = data.get("from_deg", 0.0)
    if not _finite(direction) or not 0 <= direction < 360:
        raise ValueError(f"{where}.from_deg: must be in [0, 360), got {short(direction)}")
    return WindVector(float(speed), float(direction))


def _round(data: Any, where: str) -> RoundWind:
    nominal = _vector(data, where)
    members = data.get("ensemble", [])
    if not isinstance(members, list):
        raise ValueError(f"{where}.ensemble: expected a list of winds, got {short(members)}")
    if len(members) > MAX_ENSEMBLE:
        raise ValueError(f"{where}.ensemble: at most {MAX_ENSEMBLE} members, got {len(members)}")
    ensemble = []
    for k, item in enumerate(members):
        if isinstance(item, Mapping) and ({"ensemble", "by_round"} & set(item)):
            raise ValueError(f"{where}.ensemble[{k}]: a member is {{speed_mps, from_deg}} only")
        ensemble.append(_vector(item, f"{where}.ensemble[{k}]"))
    return RoundWind(nominal, tuple(ensemble))




def wind_from_dict(data: Any, rounds: int) -> Wind:
    """The ``wind`` object of a scenario (``formats.md``), checked.

    Raises
    ------
    ValueError
        Naming the field (``wind.speed_mps``, ``wind.by_round[3].from_deg``...).
    """
    nominal = _round(data, "wind")
    by_round = None
    if "by_round" in data:
        items = data["by_round"]
        if not isinstance(items, list):
            raise ValueError(f"wind.by_round: expected a list of {rounds} winds, got "
                             f"{short(items)}")
        if len(items) != rounds:
            raise ValueError(f"wind.by_round: needs one wind per round ({rounds}), got "
                             f"{len(items)}")
        out = []
        for k, item in enumerate(items):
            if isinstance(item, Mapping) and "by_round" in item:
                raise ValueError(f"wind.by_round[{k}]: a round's wind has no by_round")
            out.append(_round(item, f"wind.by_round[{k}]"))
        by_round = tuple(out)
    return Wind(nominal, by_round)
