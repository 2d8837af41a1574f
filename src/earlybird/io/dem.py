"""Terrain from a raster: a DEM resampled into the scenario's grid.

Any raster rasterio (GDAL) reads with a coordinate reference system
(GeoTIFF in any CRS, SRTM ``.hgt``, ...), band 1 in metres above sea level,
is reprojected bilinearly onto a grid of the scenario's planar frame (the
local azimuthal-equidistant projection of :mod:`earlybird.io.geo`) over the
map's extent, and becomes the ``terrain`` of ``formats.md``. The cell size
is a setting; by default the raster's own resolution in metres.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from earlybird.errors import InputError
from earlybird.model.terrain import MAX_TERRAIN_SAMPLES, Terrain


def terrain_from_raster(path: str | os.PathLike[str], geo_origin: tuple[float, float],
                        extent: tuple[float, float, float, float], agl_m: float,
                        cell_m: float | None = None, label: str | None = None) -> Terrain:
    """The terrain of the map whose planar ``extent`` (x0, y0, x1, y1, metres
    in the projection centred on ``geo_origin``) the flights stay in.

    Raises
    ------
    InputError
        In one line naming the file: unreadable, no CRS, a grid too large,
        or no ground height over part of the map (no data, or a map outside
        the raster), with the extents in degrees.
    """
    name = label or str(path)
    try:
        import rasterio
        from affine import Affine
        from rasterio.warp import (
            Resampling,
            calculate_default_transform,
            reproject,
            transform_bounds,
        )
    except ImportError:
        raise InputError(f"{name}: reading a DEM needs rasterio "
                         "(pip install 'earlybird[raster]')") from None
    import warnings

    from earlybird.io.geo import _projection

    _, inverse = _projection(*geo_origin)
    aeqd = (f"+proj=aeqd +lat_0={geo_origin[1]!r} +lon_0={geo_origin[0]!r} +datum=WGS84 "
            "+units=m +no_defs")
    try:
        with warnings.catch_warnings(), rasterio.open(path) as src:
            warnings.simplefilter("ignore")
            if src.crs is None:
                raise InputError(f"{name}: the raster has no coordinate reference system "
                                 "(not a DEM of a map?)")
            if cell_m is None:
                transform, _, _ = calculate_default_transform(
                    src.crs, aeqd, src.width, src.height, *src.bounds)
                cell_m = float(min(abs(transform.a), abs(transform.e)))
            covered = transform_bounds(src.crs, "EPSG:4326", *src.bounds, densify_pts=21)
            x0, y0, x1, y1 = extent
            margin = 2 * cell_m
            ox = math.floor((x0 - margin) / cell_m) * cell_m
            oy = math.floor((y0 - margin) / cell_m) * cell_m
            cols = int(math.ceil((x1 + margin - ox) / cell_m)) + 1
            rows = int(math.ceil((y1 + margin - oy) / cell_m)) + 1
            if rows * cols > MAX_TERRAIN_SAMPLES:
                raise InputError(
                    f"{name}: {rows:,} x {cols:,} samples of {cell_m:g} m over the map, more "
                    f"than {MAX_TERRAIN_SAMPLES:,}: a coarser terrain_cell_m (at least "
                    f"{cell_m * math.sqrt(rows * cols / MAX_TERRAIN_SAMPLES):.0f} m)")
            grid = np.full((rows, cols), np.nan)
            top = oy + (rows - 1) * cell_m
            reproject(source=rasterio.band(src, 1), destination=grid,
                      src_nodata=src.nodata, dst_nodata=np.nan,
                      dst_transform=Affine(cell_m, 0.0, ox - cell_m / 2, 0.0, -cell_m,
                                           top + cell_m / 2),
                      dst_crs=aeqd, resampling=Resampling.bilinear)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - rasterio's complaint, one line
        raise InputError(f"{name}: cannot read this raster ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
    heights = np.flipud(grid)  # rows from south to north
    heights[~np.isfinite(heights)] = np.nan
    missing = np.isnan(heights)
    if missing.any():
        i, j = np.nonzero(missing)
        xs, ys = ox + j * cell_m, oy + i * cell_m
        lon, lat = inverse.transform(np.array([xs.min(), xs.max()]),
                                     np.array([ys.min(), ys.max()]))
        raise InputError(
            f"{name}: no ground height at {int(missing.sum()):,} of the {rows * cols:,} "
            f"samples over the map (lon {min(lon):.5f}..{max(lon):.5f}, lat "
            f"{min(lat):.5f}..{max(lat):.5f}; the raster covers lon {covered[0]:.5f}.."
            f"{covered[2]:.5f}, lat {covered[1]:.5f}..{covered[3]:.5f}): no data there, or "
            "the map reaches beyond the raster (fill its voids, or a raster that covers "
            "the map)")
    try:
        return Terrain(origin=(ox, oy), cell_m=cell_m, heights=heights, agl_m=agl_m)
    except ValueError as exc:
        raise InputError(f"{name}: {exc}") from None


def map_extent(points: Any) -> tuple[float, float, float, float]:
    """(x0, y0, x1, y1) of planar points (N, 2): where flights stay (legs run
    between stops, and around zones through their corners)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return (float(points[:, 0].min()), float(points[:, 1].min()),
            float(points[:, 0].max()), float(points[:, 1].max()))
