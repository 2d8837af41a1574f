"""Search areas split into inspection points (``earlybird areas``).

For each area, the region to see is the polygon minus its holes, minus the
no-fly zones, inside the boundary. It is covered by the discs of radius r
(half the footprint) around the points of a triangular lattice laid along
the area's longest side (the long side of its minimum rotated rectangle):
lanes spaced 1.5 r apart, points along a lane sqrt(3) r apart, every other
lane shifted by half of that. Each point's Voronoi cell is then a regular
hexagon of circumradius r, inside its disc, and the cells tile the plane,
so the discs cover everything: the thinnest covering of the plane by equal
discs (Kershner 1939), 2 / (3 sqrt 3) = 0.385 points per r^2, 23 % fewer
than a square grid. The lanes are what a boustrophedon flight follows.

A lattice point in the free region is kept; its value is the area's value
times the share of the region its cell holds (so an area's points add up
to its value). A cell whose lattice point is outside the free region (in a
zone, a hole, past the boundary) but meets it: when the discs of the kept
points already see its piece (a sliver along the edge), the piece goes to
the nearest of them; otherwise a point moves to the part of the piece
nearest the lattice position, and if its disc then misses part of the
piece, the rest gets a point of its own (values split by area), until the
piece is covered. An area smaller than one cell becomes one point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from earlybird.errors import InputError, short
from earlybird.model.airspace import shapely_module
from earlybird.model.areas import Area
from earlybird.model.limits import MAX_TARGETS
from earlybird.model.scenario import Scenario, Target

IDEAL_POINTS_PER_R2 = 2.0 / (3.0 * math.sqrt(3.0))
"""Points per r^2 of the thinnest covering lattice (the triangular one)."""


@dataclass(frozen=True)
class AreaPoints:
    """What :func:`derive_points` made of one area."""

    area: str
    points: int
    region_m2: float
    ideal: float
    """The lattice count the region's size asks for: region / (1.5 sqrt(3) r^2)."""
    notes: tuple[str, ...] = ()


def derive_points(scenario: Scenario, priority: Any = None
                  ) -> tuple[Scenario, list[AreaPoints]]:
    """The scenario with each area's inspection points as targets (replacing
    the points it had), and what was made of each area.

    ``priority``: (polygon, value) cells of a probability map (planar
    shapely polygons), or a raster's sampling function (:func:`read_raster`).
    A point's share of its area's value is then the sum over cells of the
    cell's value times the share of the cell its piece of the area covers
    (for a raster: the raster's integral over its piece), instead of its
    share of the area; an area the map misses keeps the uniform split (said).

    Raises
    ------
    InputError
        An area with nothing to inspect (inside the no-fly zones or outside
        the boundary), or more points than the limits allow (said at once,
        with the number).
    """
    kept = [t for t in scenario.targets if t.area is None
            or t.area not in {a.id for a in scenario.areas}]
    taken = {t.id for t in kept}
    regions, expected = _regions(scenario)
    refuse_too_many_points(scenario, MAX_TARGETS, "targets a scenario may have", expected)
    made: list[Target] = []
    report = []
    for area, region in zip(scenario.areas, regions, strict=True):
        points, values, notes = _lattice(area, region, priority)
        digits = max(4, len(str(len(points))))
        for k, ((x, y), value) in enumerate(zip(points, values, strict=True)):
            pid = f"{area.id}/{k + 1:0{digits}d}"
            while pid in taken:
                pid += "'"
            taken.add(pid)
            made.append(Target(id=pid, xy=(round(float(x), 3), round(float(y), 3)),
                               hover_s=area.hover_s, value=float(value), area=area.id,
                               radius_m=area.radius_m))
        ideal = region.area / (1.5 * math.sqrt(3) * area.radius_m**2)
        report.append(AreaPoints(area.id, len(points), float(region.area), ideal, tuple(notes)))
    return replace(scenario, targets=tuple(kept) + tuple(made)), report


def _regions(scenario: Scenario) -> tuple[list[Any], float]:
    """Each area's free region and the lattice's point count over them all."""
    expected = 0.0
    regions = []
    for area in scenario.areas:
        region = area_region(scenario, area)
        if region.is_empty or region.area <= 0:
            raise InputError(f"areas[{area.id}]: nothing to inspect: the area lies entirely "
                             "inside the no-fly zones or outside the boundary")
        regions.append(region)
        expected += region.area / (1.5 * math.sqrt(3) * area.radius_m**2)
    return regions, expected


def refuse_too_many_points(scenario: Scenario, limit: int, what: str,
                           expected: float | None = None) -> None:
    """Refuse, before any point is made, areas whose inspection points (the
    lattice's count over their free regions, 30 % of margin for the edges)
    and the other targets would exceed ``limit`` (``what`` names it)."""
    if expected is None:
        expected = _regions(scenario)[1]
    kept = sum(1 for t in scenario.targets if t.area is None
               or t.area not in {a.id for a in scenario.areas})
    if kept + 1.3 * expected > limit:
        finest = min(scenario.areas, key=lambda a: a.footprint_m)
        raise InputError(f"areas: about {int(expected):,} inspection points (footprint_m "
                         f"{finest.footprint_m:g}) and {kept:,} targets is more than the "
                         f"{limit:,} {what}: a larger footprint_m or smaller areas")


def _raster_mass(piece: Any, sample: Any, r: float, shapely: Any) -> float:
    """The integral of a raster's density over ``piece``: its mean at the
    points of a grid (spacing r / 4) inside the piece, times the piece's area."""
    lo_x, lo_y, hi_x, hi_y = piece.bounds
    step = r / 4.0
    xs = np.arange(lo_x + step / 2, hi_x, step)
    ys = np.arange(lo_y + step / 2, hi_y, step)
    gx, gy = np.meshgrid(xs if len(xs) else [0.5 * (lo_x + hi_x)],
                         ys if len(ys) else [0.5 * (lo_y + hi_y)])
    inside = shapely.contains_xy(piece, gx.ravel(), gy.ravel())
    if not inside.any():
        p = piece.representative_point()
        values = sample(np.array([[p.x, p.y]]))
    else:
        values = sample(np.column_stack([gx.ravel()[inside], gy.ravel()[inside]]))
    return float(np.nanmean(np.clip(values, 0, None))) * piece.area if len(values) else 0.0


MAX_RASTER_CELLS = 16_000_000
"""Most raster cells read for a priority map (128 MB as float64): the window
over the areas is read at a coarser resolution (the mean of each block,
which keeps the map's mass) beyond it."""


def read_raster(path: str, scenario: Scenario) -> Any:
    """A GeoTIFF probability raster (band 1, rasterio) as a function from
    planar points of the scenario to the raster's value there (0 outside it
    and at nodata). The scenario needs its map origin: the points are
    projected to lon/lat, then into the raster's CRS (pyproj). Only the
    window over the scenario's areas is read, at most
    :data:`MAX_RASTER_CELLS` cells of it (averaged blocks beyond), so a
    huge raster costs what the areas need, not its size."""
    try:
        import rasterio
        from rasterio.enums import Resampling
        from rasterio.windows import Window, from_bounds
    except ImportError:
        raise InputError(f"{path}: reading a GeoTIFF needs rasterio "
                         "(pip install 'earlybird[raster]')") from None
    if scenario.geo_origin is None:
        raise InputError(f"{path}: a raster needs the scenario's map origin (geo): the "
                         "scenario is in planar metres only")
    import warnings

    from pyproj import Transformer

    from earlybird.io.geo import _projection

    _, inverse = _projection(*scenario.geo_origin)  # planar -> lon/lat
    try:
        with warnings.catch_warnings(record=True) as said, rasterio.open(path) as src:
            warnings.simplefilter("always")
            crs = src.crs
            if crs is None:
                raise InputError(f"{path}: the raster has no coordinate reference system "
                                 "(not a GeoTIFF of a map?)")
            to_raster = Transformer.from_crs("EPSG:4326", crs.to_wkt(), always_xy=True)
            window = _areas_window(scenario, inverse, to_raster, src, from_bounds, Window)
            if window is None:
                raise InputError(f"{path}: the raster does not cover the scenario's areas")
            rows, cols = int(window.height), int(window.width)
            shrink = max(1.0, math.sqrt(rows * cols / MAX_RASTER_CELLS))
            shape = (max(1, int(rows / shrink)), max(1, int(cols / shrink)))
            band = src.read(1, window=window, out_shape=shape, masked=True,
                            resampling=Resampling.average).astype(float)
            from affine import Affine

            # the window's pixels, each shape-th of it as large when averaged
            transform = src.window_transform(window) @ Affine.scale(cols / shape[1],
                                                                    rows / shape[0])
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - rasterio's complaint, one line
        raise InputError(f"{path}: cannot read this raster ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
    for warning in said:  # rasterio's and numpy's, as one line each naming the file
        if not issubclass(warning.category, DeprecationWarning | PendingDeprecationWarning):
            warnings.warn(f"{path}: {warning.message}", UserWarning, stacklevel=2)
    values = band.filled(np.nan)
    if not np.isfinite(values).any():
        raise InputError(f"{path}: band 1 has no finite value over the areas (nodata, NaN "
                         "or infinite everywhere)")
    if np.isinf(values).any():
        raise InputError(f"{path}: band 1 has infinite values (a probability map is finite)")
    if np.nanmin(values) < 0:
        raise InputError(f"{path}: band 1 has negative values (a probability map is >= 0)")
    band_values = np.nan_to_num(values, nan=0.0)
    rows, cols = band_values.shape
    from rasterio.transform import rowcol

    def sample(xy: np.ndarray) -> np.ndarray:
        lon, lat = inverse.transform(xy[:, 0], xy[:, 1])
        x, y = to_raster.transform(lon, lat)
        row, col = (np.asarray(v, dtype=np.int64) for v in
                    rowcol(transform, np.atleast_1d(x), np.atleast_1d(y), op=np.floor))
        ok = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        out = np.zeros(len(xy))
        out[ok] = band_values[row[ok], col[ok]]
        return out

    return sample


def _areas_window(scenario: Scenario, inverse: Any, to_raster: Any, src: Any,
                  from_bounds: Any, window_type: Any) -> Any:
    """The raster window over the scenario's areas (their bounding box, its
    edges sampled so that a curved projection stays inside), or None when
    the raster misses them."""
    shapely = shapely_module()
    boxes = [area.geometry.bounds for area in scenario.areas]
    if not boxes:
        return window_type(0, 0, src.width, src.height)
    lo_x, lo_y = min(b[0] for b in boxes), min(b[1] for b in boxes)
    hi_x, hi_y = max(b[2] for b in boxes), max(b[3] for b in boxes)
    ring = shapely.get_coordinates(shapely.segmentize(
        shapely.box(lo_x, lo_y, hi_x, hi_y).exterior, max(hi_x - lo_x, hi_y - lo_y) / 16 or 1))
    lon, lat = inverse.transform(ring[:, 0], ring[:, 1])
    x, y = to_raster.transform(lon, lat)
    window = from_bounds(float(np.min(x)), float(np.min(y)), float(np.max(x)),
                         float(np.max(y)), transform=src.transform)
    whole = window_type(0, 0, src.width, src.height)
    try:
        window = window.round_offsets(op="floor").round_lengths(op="ceil").intersection(whole)
    except Exception:  # noqa: BLE001 - rasterio: the windows do not intersect
        return None
    # a pixel of margin, the edges included
    col, row = max(0, int(window.col_off) - 1), max(0, int(window.row_off) - 1)
    width = min(src.width - col, int(window.width) + 2)
    height = min(src.height - row, int(window.height) + 2)
    return window_type(col, row, width, height) if width > 0 and height > 0 else None


def read_priority(path: str, scenario: Scenario) -> Any:
    """Priority from a file: a GeoTIFF (``.tif``, ``.tiff``: :func:`read_raster`),
    or GeoJSON cells, Polygon or MultiPolygon features with a ``value`` each,
    in lon/lat when the scenario has a map origin (projected like the
    scenario), else in its planar metres."""
    from earlybird.io.inputs import load_json

    if str(path).lower().endswith((".tif", ".tiff")):
        return read_raster(path, scenario)
    shapely = shapely_module()
    data = load_json(path)
    features = data.get("features") if isinstance(data, dict) else None
    if not isinstance(features, list):
        raise InputError(f"{path}: expected a GeoJSON FeatureCollection of polygons with a "
                         "'value' each")
    forward = None
    if scenario.geo_origin is not None:
        from earlybird.io.geo import _projection

        forward, _ = _projection(*scenario.geo_origin)
    cells = []
    for k, feature in enumerate(features):
        where = f"{path}: features[{k}]"
        props = (feature.get("properties") or {}) if isinstance(feature, dict) else {}
        value = props.get("value") if isinstance(props, dict) else None
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not (
                math.isfinite(value) and value >= 0):
            raise InputError(f"{where}: value: expected a number >= 0, got {short(value)}")
        try:
            geometry = shapely.geometry.shape(feature.get("geometry"))
        except Exception as exc:  # noqa: BLE001 - shapely's complaint, one line
            raise InputError(f"{where}: geometry: {exc}") from None
        if geometry.geom_type not in ("Polygon", "MultiPolygon") or geometry.is_empty:
            raise InputError(f"{where}: geometry: expected a Polygon or MultiPolygon, got "
                             f"{geometry.geom_type}")
        if forward is not None:
            geometry = shapely.transform(geometry, lambda xy: np.column_stack(
                forward.transform(xy[:, 0], xy[:, 1])))
        if not geometry.is_valid or geometry.area <= 0:
            raise InputError(f"{where}: geometry: not a valid polygon of positive area")
        cells.append((geometry, float(value)))
    return cells


def areas_without_points(scenario: Scenario) -> list[str]:
    """The ids of the search areas no target belongs to yet."""
    with_points = {t.area for t in scenario.targets if t.area is not None}
    return [a.id for a in scenario.areas if a.id not in with_points]


def with_area_points(scenario: Scenario) -> Scenario:
    """The scenario with points for every search area that has none yet
    (GeoJSON input, an area drawn in the web planner); as it is otherwise."""
    if not areas_without_points(scenario):
        return scenario
    return derive_points(scenario)[0]


def area_region(scenario: Scenario, area: Area) -> Any:
    """What there is to see of an area: its polygon minus its holes and the
    no-fly zones, inside the boundary (shapely)."""
    region = area.geometry
    airspace = scenario.airspace
    if airspace is not None and airspace.no_fly:
        region = region.difference(airspace.zones)
    if airspace is not None and airspace.boundary is not None:
        region = region.intersection(airspace.boundary_geometry)
    return region


def lane_angle(geometry: Any) -> float:
    """The direction (radians) of the longest side of the minimum rotated
    rectangle of ``geometry``: the lanes' direction."""
    shapely = shapely_module()
    rect = shapely.minimum_rotated_rectangle(geometry)
    xy = np.asarray(rect.exterior.coords)[:4] if rect.geom_type == "Polygon" else np.asarray(
        shapely.get_coordinates(rect))[:2]
    if len(xy) < 2:
        return 0.0
    sides = np.diff(np.vstack([xy, xy[:1]]), axis=0)
    longest = sides[int(np.argmax(np.hypot(sides[:, 0], sides[:, 1])))]
    return float(math.atan2(longest[1], longest[0]))


BAND_LANES = 4
"""Up to this many lanes, a narrow area (under 2 * BAND_LANES radii across its
lanes) also tries the band layout (:func:`_band_layout`)."""


def _lattice(area: Area, region: Any, priority: Any = None
             ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(points (n, 2), values (n,), notes) for one area's region (module
    docstring): the triangular lattice, or for a narrow area the band layout
    when it needs fewer points."""
    shapely = shapely_module()
    r = area.radius_m
    notes: list[str] = []
    theta = lane_angle(region)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])  # lattice frame (u along lanes, v across) -> plane
    coords = shapely.get_coordinates(region)
    origin = coords.mean(axis=0)
    local = (coords - origin) @ rot  # plane -> lattice frame
    shapely.prepare(region)
    best = _assign(region, *_hex_layout(local, r, rot, origin, shapely), r, shapely)
    for lanes in range(1, BAND_LANES + 1):
        layout = _band_layout(local, r, lanes, rot, origin, shapely)
        if layout is not None and len(layout[0]) < len(best[0]):
            found = _assign(region, *layout, r, shapely)
            if len(found[0]) < len(best[0]):
                best = found
    points, values = best
    total = region.area
    if not points:  # smaller than any cell's share: one point inside it
        p = region.representative_point()
        points, values = [np.array([p.x, p.y])], [region]
    if len(points) == 1 and total < math.pi * r * r:
        notes.append(f"smaller than one footprint ({total:.0f} m^2 against "
                     f"{math.pi * r * r:.0f}): one point")
    weights = shapely.area(np.asarray(values, dtype=object))
    if callable(priority):  # a raster: its density sampled over each piece
        weighted = np.array([_raster_mass(piece, priority, r, shapely) for piece in values])
        if weighted.sum() > 0:
            weights = weighted
        else:
            notes.append("the raster is 0 (or absent) over it: its value is split by area")
    elif priority:
        weighted = np.zeros(len(values))
        for cell, value in priority:
            if value <= 0 or not shapely.intersects(cell, region):
                continue
            weighted += value * shapely.area(shapely.intersection(
                np.asarray(values, dtype=object), cell)) / cell.area
        if weighted.sum() > 0:
            weights = weighted
        else:
            notes.append("no priority cell meets it: its value is split by area")
    return np.asarray(points), area.value * weights / weights.sum(), notes


def _hex_layout(local: np.ndarray, r: float, rot: np.ndarray, origin: np.ndarray,
                shapely: Any) -> tuple[np.ndarray, Any]:
    """The triangular lattice over the region's lattice-frame coordinates
    ``local``: (points in the plane, lane by lane, boustrophedon; their
    hexagonal cells, circumradius r)."""
    umin, vmin = local.min(axis=0) - 2 * r
    umax, vmax = local.max(axis=0) + 2 * r
    du, dv = math.sqrt(3) * r, 1.5 * r
    lanes = np.arange(math.floor(vmin / dv), math.ceil(vmax / dv) + 1)
    centres = []
    for j in lanes:
        shift = 0.5 * du if j % 2 else 0.0
        u = np.arange(math.floor((umin - shift) / du), math.ceil((umax - shift) / du) + 1) * du
        u = u + shift
        if j % 2:  # boustrophedon order: every other lane backwards
            u = u[::-1]
        centres.append(np.column_stack([u, np.full(len(u), j * dv)]))
    grid = np.vstack(centres)
    # hexagonal cells (pointy along v): circumradius r
    angles = np.radians(30.0 + 60.0 * np.arange(6))
    hexagon = np.column_stack([r * np.cos(angles), r * np.sin(angles)])
    cells = shapely.polygons((grid[:, None, :] + hexagon[None, :, :]) @ rot.T + origin)
    return grid @ rot.T + origin, cells


def _band_layout(local: np.ndarray, r: float, lanes: int, rot: np.ndarray,
                 origin: np.ndarray, shapely: Any) -> tuple[np.ndarray, Any] | None:
    """``lanes`` straight lanes across the region's width W (its extent across
    the lane direction), each holding a band of half-width h = W / (2 lanes)
    with points d = 2 sqrt(r^2 - h^2) apart: the rectangles d x 2h around them
    tile the bands and lie inside their discs. A strip narrower than a
    footprint gets one lane (a 30 m strip at r = 20: 26.5 m apart, against
    three lanes of the lattice). None when the bands would be too wide (h >= r)."""
    umin, vmin = local.min(axis=0)
    umax, vmax = local.max(axis=0)
    half = (vmax - vmin) / (2 * lanes)
    if half >= 0.98 * r:
        return None
    step = 2.0 * math.sqrt(r * r - half * half)
    count = max(1, math.ceil((umax - umin) / step - 1e-9))
    u = 0.5 * (umin + umax) + (np.arange(count) - 0.5 * (count - 1)) * step
    centres = []
    for j in range(lanes):
        along = u[::-1] if j % 2 else u  # boustrophedon
        centres.append(np.column_stack([along, np.full(count, vmin + (2 * j + 1) * half)]))
    grid = np.vstack(centres)
    box = np.array([[-step / 2, -half], [step / 2, -half], [step / 2, half], [-step / 2, half]])
    cells = shapely.polygons((grid[:, None, :] + box[None, :, :]) @ rot.T + origin)
    return grid @ rot.T + origin, cells


def _assign(region: Any, plane: np.ndarray, cells: Any, r: float, shapely: Any
            ) -> tuple[list[np.ndarray], list[Any]]:
    """Points and the pieces of the region they stand for, from a layout's
    points and cells (module docstring): a point in the free region keeps its
    cell's piece; a sliver its neighbours' discs see goes to the nearest; any
    other piece gets points of its own (:func:`_cover`)."""
    meets = shapely.intersects(cells, region)
    total = region.area
    points: list[np.ndarray] = []
    values: list[Any] = []
    pieces = shapely.intersection(cells[meets], region)
    centres = plane[meets]
    keep = ~shapely.is_empty(pieces) & (shapely.area(pieces) > 1e-9 * total)
    anchored = keep & shapely.intersects_xy(region, centres[:, 0], centres[:, 1])
    for k in np.flatnonzero(anchored):  # layout points in the free region stay
        points.append(centres[k])
        values.append(pieces[k])
    discs = shapely.buffer(shapely.points(centres[anchored]), r, quad_segs=16)
    tree = shapely.STRtree(discs)
    anchors = np.flatnonzero(anchored)
    for k in np.flatnonzero(keep & ~anchored):
        piece = pieces[k]
        near = tree.query(piece, predicate="intersects")
        if len(near):  # a sliver the neighbours' discs already see: theirs
            rest = shapely.difference(piece, shapely.union_all(discs[near]))
            if rest.is_empty or rest.area <= 1e-6 * piece.area:
                d = np.hypot(*(centres[anchors[near]] - centres[k]).T)
                j = int(near[int(np.argmin(d))])
                values[j] = shapely.union(values[j], piece)
                continue
        _cover(piece, centres[k], r, points, values, shapely)
    return points, values


def _cover(piece: Any, centre: np.ndarray, r: float, points: list, values: list,
           shapely: Any) -> None:
    """Points inside ``piece`` whose discs cover it, starting nearest ``centre``."""
    from shapely.ops import nearest_points

    rest = piece
    for _ in range(8):
        if rest.is_empty or rest.area <= 1e-6 * piece.area:
            return
        near = nearest_points(rest, shapely.Point(centre))[0]
        point = _inside(rest, np.array([near.x, near.y]), shapely)
        disc = shapely.Point(point).buffer(r, quad_segs=16)
        seen = shapely.intersection(rest, disc)
        points.append(point)
        values.append(seen)
        rest = shapely.difference(rest, disc)
    if not rest.is_empty and rest.area > 0:  # what is left: a last point in it
        p = rest.representative_point()
        points.append(np.array([p.x, p.y]))
        values.append(rest)


def _inside(piece: Any, point: np.ndarray, shapely: Any, step: float = 0.05) -> np.ndarray:
    """``point`` (on the edge of ``piece``, next to a zone) moved ``step``
    metres into the piece, so that rounding the coordinates never puts it
    inside the zone."""
    inner = piece.representative_point()
    towards = np.array([inner.x, inner.y]) - point
    length = float(np.hypot(*towards))
    moved = point + towards * min(1.0, step / length) if length > 0 else point
    rounded = np.round(moved, 3)
    return rounded if shapely.intersects_xy(piece, rounded[0], rounded[1]) else np.array(
        [inner.x, inner.y])


def coverage(scenario: Scenario, area_id: str) -> float:
    """The share of an area's region (minus no-fly zones) that the discs of
    its points cover (shapely union)."""
    shapely = shapely_module()
    area = next((a for a in scenario.areas if a.id == area_id), None)
    if area is None:
        raise ValueError(f"no area {short(area_id)}")
    region = area_region(scenario, area)
    idx = [i for i, t in enumerate(scenario.targets) if t.area == area_id]
    if not idx or region.area <= 0:
        return 0.0
    xy = scenario.target_xy[idx]
    radius = np.array([scenario.targets[i].radius_m or area.radius_m for i in idx])
    discs = shapely.buffer(shapely.points(xy), radius, quad_segs=32)
    seen = shapely.intersection(shapely.unary_union(discs), region)
    return float(seen.area / region.area)
