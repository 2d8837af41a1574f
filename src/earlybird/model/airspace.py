"""Restricted airspace of a planar scenario: no-fly zones and an operating boundary.

The scenario keys ``no_fly`` and ``boundary`` (``formats.md``, "Optional
keys: restricted airspace"): zones are polygons (exterior ring, optional
holes of free airspace) no flight may enter; the boundary is a ring
flights must stay inside. Zones may overlap (their union counts). Margins
are already in the polygons (a geographic input buffers its zones by its
``clearance_m`` before they reach this form: :mod:`earlybird.io.geo`).

Geometry is shapely 2's (validity, predicates, set operations); it is
imported only when a scenario has restricted airspace
(``pip install earlybird[airspace]``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import short
from earlybird.validate import MAX_COORDINATE_M, is_finite_number

Ring = tuple[tuple[float, float], ...]


def shapely_module() -> Any:
    """The ``shapely`` module (2.x), or an ImportError that says how to install it."""
    try:
        import shapely
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("restricted airspace (no_fly, boundary) needs shapely 2: "
                          "pip install 'earlybird[airspace]'") from exc
    return shapely


def _ring(owner: str, value: Any) -> Ring:
    """A validated ring: >= 3 distinct finite vertices, closing vertex dropped."""
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{owner}: must be a list of [x, y] vertices, got {short(value)}")
    points = []
    for k, vertex in enumerate(value):
        if (not isinstance(vertex, (list, tuple)) or len(vertex) != 2
                or not all(is_finite_number(c) for c in vertex)):
            raise ValueError(f"{owner}[{k}]: must be two finite numbers, got {short(vertex)}")
        if max(abs(vertex[0]), abs(vertex[1])) > MAX_COORDINATE_M:
            raise ValueError(f"{owner}[{k}]: {short(list(vertex))} is beyond the planar range "
                             f"of +-{MAX_COORDINATE_M:g} m")
        points.append((float(vertex[0]), float(vertex[1])))
    if len(points) > 1 and points[0] == points[-1]:
        points.pop()  # the repeated closing vertex
    if len(set(points)) < 3:
        raise ValueError(f"{owner}: a ring needs at least 3 distinct vertices, got "
                         f"{len(set(points))}")
    return tuple(points)


def _simple(owner: str, ring: Ring) -> None:
    shapely = shapely_module()
    ring_geometry = shapely.linearrings(ring)
    if not shapely.is_simple(ring_geometry):
        polygon = shapely.polygons(ring)
        reason = shapely.is_valid_reason(polygon)
        raise ValueError(f"{owner}: the ring is not simple ({_reason(reason)})")


def _reason(reason: str) -> str:
    """shapely's explanation, 'Self-intersection[450 650]', as 'self-intersection at (450, 650)'."""
    if "[" in reason and reason.endswith("]"):
        what, where = reason[:-1].split("[", 1)
        coords = where.split()
        if len(coords) == 2:
            return f"{what.strip().lower()} at ({coords[0]}, {coords[1]})"
    return reason.lower()


@dataclass(frozen=True)
class Zone:
    """One no-fly zone: an exterior ring and optional holes (free airspace)."""

    id: str
    polygon: Ring
    holes: tuple[Ring, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise ValueError(f"no_fly: zone id must be a non-empty string, got {short(self.id)}")
        owner = f"no_fly[{self.id}]"
        object.__setattr__(self, "polygon", _ring(f"{owner}.polygon", self.polygon))
        if not isinstance(self.holes, (list, tuple)):
            raise ValueError(f"{owner}.holes: must be a list of rings, got {short(self.holes)}")
        object.__setattr__(self, "holes", tuple(
            _ring(f"{owner}.holes[{k}]", hole) for k, hole in enumerate(self.holes)))
        _simple(f"{owner}.polygon", self.polygon)
        for k, hole in enumerate(self.holes):
            _simple(f"{owner}.holes[{k}]", hole)
        shapely = shapely_module()
        shell = shapely.polygons(self.polygon)
        for k, hole in enumerate(self.holes):
            if not shapely.contains(shell, shapely.polygons(hole)):
                raise ValueError(f"{owner}.holes[{k}]: the hole is not inside the zone's polygon")
        reason = shapely.is_valid_reason(self.geometry)
        if reason != "Valid Geometry":
            raise ValueError(f"{owner}: invalid polygon ({_reason(reason)})")

    @cached_property
    def geometry(self) -> Any:
        return shapely_module().Polygon(self.polygon, self.holes)


@dataclass(frozen=True)
class Airspace:
    """Where drones may fly: outside every zone's interior, inside the boundary."""

    no_fly: tuple[Zone, ...] = ()
    boundary: Ring | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "no_fly", tuple(self.no_fly))
        from earlybird.model.limits import MAX_ZONES

        if len(self.no_fly) > MAX_ZONES:
            raise ValueError(f"no_fly: at most {MAX_ZONES:,} zones (the leg matrix grows with "
                             f"them), got {len(self.no_fly):,}")
        seen: set[str] = set()
        for zone in self.no_fly:
            if not isinstance(zone, Zone):
                raise ValueError(f"no_fly: not a zone, got {short(zone)}")
            if zone.id in seen:
                raise ValueError(f"no_fly: duplicate zone id {zone.id!r}")
            seen.add(zone.id)
        if self.boundary is not None:
            object.__setattr__(self, "boundary", _ring("boundary", self.boundary))
            _simple("boundary", self.boundary)

    @property
    def empty(self) -> bool:
        return not self.no_fly and self.boundary is None

    @cached_property
    def zones(self) -> Any:
        """The union of the zones (a shapely geometry, possibly empty)."""
        shapely = shapely_module()
        return shapely.unary_union([zone.geometry for zone in self.no_fly])

    @cached_property
    def boundary_geometry(self) -> Any:
        return None if self.boundary is None else shapely_module().Polygon(self.boundary)

    def blocking_zone(self, xy: NDArray[np.float64]) -> list[str | None]:
        """For each point: the id of a zone whose interior holds it, or
        ``"boundary"`` when it lies outside the boundary, or None (free)."""
        shapely = shapely_module()
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        out: list[str | None] = [None] * len(xy)
        if self.boundary is not None:
            outside = ~shapely.intersects_xy(self.boundary_geometry, xy[:, 0], xy[:, 1])
            for k in np.flatnonzero(outside):
                out[k] = "boundary"
        for zone in self.no_fly:
            shapely.prepare(zone.geometry)
            inside = shapely.contains_xy(zone.geometry, xy[:, 0], xy[:, 1])
            for k in np.flatnonzero(inside):
                if out[k] is None:
                    out[k] = zone.id
        return out

    def free_region(self, points: NDArray[np.float64]) -> Any:
        """The closed region flights may use, as one prepared shapely geometry:
        the boundary (or a box around the points and zones: shortest paths
        bend only at zone vertices, so they never leave that box) minus the
        zones."""
        shapely = shapely_module()
        if self.boundary is not None:
            region = self.boundary_geometry
        else:
            corners = [np.asarray(points, dtype=float).reshape(-1, 2)]
            corners += [np.asarray(zone.polygon) for zone in self.no_fly]
            allxy = np.vstack(corners)
            lo, hi = allxy.min(axis=0), allxy.max(axis=0)
            pad = 1.0 + 1e-6 * float((hi - lo).max())
            region = shapely.box(lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)
        free = region.difference(self.zones) if self.no_fly else region
        shapely.prepare(free)
        return free

    # The scenario JSON form (formats.md)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.no_fly:
            out["no_fly"] = []
            for zone in self.no_fly:
                entry: dict[str, Any] = {"id": zone.id,
                                         "polygon": [list(v) for v in zone.polygon]}
                if zone.holes:
                    entry["holes"] = [[list(v) for v in hole] for hole in zone.holes]
                out["no_fly"].append(entry)
        if self.boundary is not None:
            out["boundary"] = [list(v) for v in self.boundary]
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Airspace | None:
        """The airspace of a scenario document, or None without ``no_fly``/``boundary``."""
        if "no_fly" not in data and "boundary" not in data:
            return None
        raw = data.get("no_fly", [])
        if not isinstance(raw, list):
            raise ValueError(f"no_fly: must be a list of zones, got {short(raw)}")
        zones = []
        for k, item in enumerate(raw):
            if not isinstance(item, dict):
                raise ValueError(f"no_fly[{k}]: must be an object, got {short(item)}")
            unknown = set(item) - {"id", "polygon", "holes", "name"}
            if unknown:
                raise ValueError(f"no_fly[{k}]: unknown key {sorted(unknown)[0]!r}")
            if "polygon" not in item:
                raise ValueError(f"no_fly[{k}]: missing key 'polygon'")
            zone_id = item.get("id", f"zone{k + 1}")
            if not isinstance(zone_id, str) or not zone_id:
                raise ValueError(f"no_fly[{k}].id: must be a non-empty string, "
                                 f"got {short(zone_id)}")
            zones.append(Zone(id=zone_id, polygon=item["polygon"],
                              holes=item.get("holes", ())))
        boundary = data.get("boundary")
        return cls(no_fly=tuple(zones), boundary=boundary)


def _polygons_of(geometry: Any) -> list[tuple[Ring, tuple[Ring, ...]]]:
    """(shell, holes) of each non-empty polygon of a (multi)polygon."""
    shapely = shapely_module()
    parts = [g for g in shapely.get_parts(geometry) if not g.is_empty]
    return [(tuple(g.exterior.coords), tuple(tuple(h.coords) for h in g.interiors))
            for g in parts if g.geom_type == "Polygon"]


def grown_zone(zone: Zone, clearance_m: float) -> list[tuple[Ring, tuple[Ring, ...]]]:
    """The polygons of ``zone`` grown by ``clearance_m`` metres (mitred corners,
    at most twice the clearance out at a sharp one): the airspace a drone
    keeps out of, so that its track never comes nearer the zone than that."""
    if not clearance_m:
        return _polygons_of(zone.geometry)
    return _polygons_of(zone.geometry.buffer(float(clearance_m), join_style="mitre",
                                             mitre_limit=2.0))


def shrunk_boundary(zone: Zone, clearance_m: float) -> Ring:
    """The operating area ``zone`` shrunk by ``clearance_m`` metres: its shell.

    Raises
    ------
    ValueError
        When the shrunk area is empty or in pieces.
    """
    parts = _polygons_of(zone.geometry.buffer(-float(clearance_m), join_style="mitre"))
    if len(parts) != 1:
        raise ValueError(f"the boundary shrunk by the clearance of {clearance_m:g} m "
                         f"is {'empty' if not parts else 'in pieces'}")
    return parts[0][0]
