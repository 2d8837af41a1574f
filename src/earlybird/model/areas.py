"""Search areas (formats.md, "Optional keys: search areas").

An area is a polygon to search (holes allowed, rings as for ``no_fly``),
with its total priority ``value`` and the ``footprint_m`` of the sensor (the
diameter of the ground disc it sees). It is searched through inspection
points, ordinary targets that carry ``area`` and ``radius_m``
(:func:`earlybird.operations.areas.derive_points` makes them), so every
solver, bound and check works on it unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from earlybird.errors import short
from earlybird.model.airspace import Ring, _reason, _ring, _simple, shapely_module
from earlybird.validate import is_finite_number


@dataclass(frozen=True)
class Area:
    """One search area: polygon, holes, total value and sensor footprint."""

    id: str
    polygon: Ring
    value: float
    footprint_m: float
    holes: tuple[Ring, ...] = ()
    name: str = ""
    hover_s: float = 0.0
    """Seconds at each inspection point (0: pictures on the fly)."""
    altitude_m: float | None = None
    """The flying height at which the sensor sees ``footprint_m`` (known when the
    footprint came from the camera): missions fly the area's points there."""

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise ValueError(f"areas: area id must be a non-empty string, got {short(self.id)}")
        owner = f"areas[{self.id}]"
        object.__setattr__(self, "polygon", _ring(f"{owner}.polygon", self.polygon))
        if not isinstance(self.holes, (list, tuple)):
            raise ValueError(f"{owner}.holes: must be a list of rings, got {short(self.holes)}")
        object.__setattr__(self, "holes", tuple(
            _ring(f"{owner}.holes[{k}]", hole) for k, hole in enumerate(self.holes)))
        for name in ("value", "hover_s"):
            value = getattr(self, name)
            if not is_finite_number(value) or value < 0:
                raise ValueError(f"{owner}.{name}: must be a number >= 0, got {short(value)}")
        if not is_finite_number(self.footprint_m) or self.footprint_m <= 0:
            raise ValueError(f"{owner}.footprint_m: must be a number > 0, got "
                             f"{short(self.footprint_m)}")
        if self.altitude_m is not None and (not is_finite_number(self.altitude_m)
                                            or self.altitude_m <= 0):
            raise ValueError(f"{owner}.altitude_m: must be a number > 0, got "
                             f"{short(self.altitude_m)}")
        _simple(f"{owner}.polygon", self.polygon)
        for k, hole in enumerate(self.holes):
            _simple(f"{owner}.holes[{k}]", hole)
        reason = shapely_module().is_valid_reason(self.geometry)
        if reason != "Valid Geometry":
            raise ValueError(f"{owner}: invalid polygon ({_reason(reason)})")

    @cached_property
    def geometry(self) -> Any:
        return shapely_module().Polygon(self.polygon, self.holes)

    @property
    def radius_m(self) -> float:
        return self.footprint_m / 2.0

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "polygon": [list(v) for v in self.polygon],
                               "value": self.value, "footprint_m": self.footprint_m}
        if self.holes:
            out["holes"] = [[list(v) for v in hole] for hole in self.holes]
        if self.name:
            out["name"] = self.name
        if self.hover_s:
            out["hover_s"] = self.hover_s
        if self.altitude_m is not None:
            out["altitude_m"] = self.altitude_m
        return out


SHADE_RANGE = (0.06, 0.45)
"""Fill opacity of the least and of the most valuable area per square metre."""


def shading(areas: Sequence[Area]) -> list[float]:
    """Each area's fill opacity by its value per square metre, from
    ``SHADE_RANGE[0]`` (the lowest density, or every area when all are equal)
    to ``SHADE_RANGE[1]`` (the densest), so that a map shows where the
    priority is; the KML, the report and the plot use it."""
    density = [a.value / a.geometry.area if a.geometry.area > 0 else 0.0 for a in areas]
    if not density:
        return []
    low, high = min(density), max(density)
    lo, hi = SHADE_RANGE
    if high <= low:
        return [lo] * len(areas)
    return [lo + (hi - lo) * (d - low) / (high - low) for d in density]


def areas_from_dict(data: Mapping[str, Any]) -> tuple[Area, ...]:
    """The ``areas`` of a scenario document (empty without the key)."""
    raw = data.get("areas", [])
    if not isinstance(raw, list):
        raise ValueError(f"areas: must be a list of areas, got {short(raw)}")
    out, seen = [], set()
    for k, item in enumerate(raw):
        if not isinstance(item, dict):
            raise ValueError(f"areas[{k}]: must be an object, got {short(item)}")
        unknown = set(item) - {"id", "polygon", "holes", "value", "footprint_m", "name",
                               "hover_s", "altitude_m"}
        if unknown:
            raise ValueError(f"areas[{k}]: unknown key {sorted(unknown)[0]!r}")
        for key in ("id", "polygon", "value", "footprint_m"):
            if key not in item:
                raise ValueError(f"areas[{k}]: missing key {key!r}")
        area = Area(id=item["id"], polygon=item["polygon"], value=item["value"],
                    footprint_m=item["footprint_m"], holes=item.get("holes", ()),
                    name=str(item.get("name", "")), hover_s=item.get("hover_s", 0.0),
                    altitude_m=item.get("altitude_m"))
        if area.id in seen:
            raise ValueError(f"areas: duplicate area id {area.id!r}")
        seen.add(area.id)
        out.append(area)
    return tuple(out)
