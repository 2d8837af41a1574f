"""Pictures of the ground: relief shading, flight profiles, an offline basemap.

All three are drawn in the scenario's planar frame, so that the report's
SVG and the web planner's map (Leaflet in planar metres) place them with
one rectangle:

- :func:`hillshade_png`: the terrain's relief, shaded (light from the
  north-west, 45 degrees up), as a grey PNG with transparency over the
  terrain's extent;
- :func:`flight_profile`: the height of a flight and of the ground under
  it along its path (take-off and landing included);
- :func:`basemap_png`: the tiles of an MBTiles archive the user provides
  (raster: PNG, JPEG or WebP), warped from Web Mercator onto the planar
  frame pixel by pixel (pyproj), with no network.
"""

from __future__ import annotations

import io
import math
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError
from earlybird.model.scenario import Scenario

MAX_PICTURE_PX = 1600
"""The longest side of a relief or basemap picture, in pixels."""


def _png(rgba: NDArray[np.uint8]) -> bytes:
    from PIL import Image  # (matplotlib's own dependency)

    out = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(out, format="PNG", optimize=True)
    return out.getvalue()


def hillshade_png(scenario: Scenario) -> tuple[bytes, tuple[float, float, float, float]]:
    """(PNG, (x0, y0, x1, y1)): the scenario's relief shaded, over the
    terrain's extent (samples at the pixel centres' corners: the picture
    spans the grid's samples). Light from azimuth 315, 45 degrees up;
    unknown ground is transparent."""
    shade = hillshade(scenario)
    known = np.isfinite(shade)
    grey = (255 * np.where(known, shade, 0.0)).astype(np.uint8)
    alpha = np.where(known, 140, 0).astype(np.uint8)
    assert scenario.terrain is not None
    return _png(np.dstack([grey, grey, grey, alpha])), scenario.terrain.extent


def hillshade(scenario: Scenario) -> NDArray[np.float64]:
    """The relief's shading in [0, 1], rows from north to south (a picture
    over the terrain's extent, at most :data:`MAX_PICTURE_PX` a side); NaN
    where the ground is unknown."""
    terrain = scenario.terrain
    if terrain is None:
        raise ValueError("hillshade: the scenario has no terrain")
    h = np.flipud(terrain.heights)  # rows from north to south, as a picture
    step = max(1, int(math.ceil(max(h.shape) / MAX_PICTURE_PX)))
    h = h[::step, ::step]
    cell = terrain.cell_m * step
    down, east = np.gradient(np.where(np.isnan(h), np.nanmean(h), h), cell)
    north = -down  # rows run south
    # the surface's normal (-dz/dx, -dz/dy, 1) against the light's direction
    azimuth, altitude = math.radians(315.0), math.radians(45.0)
    light = (math.sin(azimuth) * math.cos(altitude), math.cos(azimuth) * math.cos(altitude),
             math.sin(altitude))
    shade = (-east * light[0] - north * light[1] + light[2]) / np.sqrt(east**2 + north**2 + 1)
    return np.where(np.isnan(h), np.nan, np.clip(shade, 0, 1))


def flight_profile(scenario: Scenario, drone: int, flight: Any, points: int = 240
                   ) -> dict[str, list[float]]:
    """Along the path of drone ``drone``'s ``flight`` (depot to depot, corners
    included): ``distance`` (m from take-off), ``ground`` and ``height``
    (m above sea level: the drone's at ground + agl_m, from and to the
    depot's ground), at most ``points`` + 4 points (the spec's samples every
    cell_m / 2, thinned evenly in distance; every stop kept)."""
    terrain = scenario.terrain
    if terrain is None:
        raise ValueError("profile: the scenario has no terrain")
    depot = scenario.depot_node(drone)
    path = scenario.legs.polyline([depot, *[int(v) for v in flight], depot])
    lengths = np.hypot(*np.diff(path, axis=0).T)
    spacing = max(terrain.cell_m / 2, float(lengths.sum()) / max(points, 1))
    xy, dist = [path[0]], [0.0]
    for (p, q), length, start in zip(zip(path[:-1], path[1:], strict=True), lengths,
                                     np.concatenate(([0.0], np.cumsum(lengths)[:-1])),
                                     strict=True):
        n = max(1, int(math.ceil(length / spacing)))
        t = np.arange(1, n + 1) / n
        xy.extend(p + t[:, None] * (q - p))
        dist.extend(start + t * length)
    ground = terrain.ground(np.asarray(xy))
    height = ground + terrain.agl_m
    d = [round(float(v), 1) for v in dist]
    g = [round(float(v), 2) for v in ground]
    z = [round(float(v), 2) for v in height]
    # take-off and landing: straight up from and down to the depot's ground
    return {"distance": [d[0], *d, d[-1]], "ground": [g[0], *g, g[-1]],
            "height": [g[0], *z, g[-1]]}


def basemap_png(scenario: Scenario, path: str | os.PathLike[str],
                extent: tuple[float, float, float, float], width_px: int = 1200) -> bytes:
    """The MBTiles archive ``path``'s raster tiles over the planar ``extent``
    (x0, y0, x1, y1) of ``scenario``, warped onto a picture ``width_px``
    wide (north up, planar metres). The zoom is the archive's deepest whose
    tiles are at least as fine as the picture's pixels (or its deepest).

    Raises
    ------
    InputError
        In one line naming the file: not an MBTiles archive, vector tiles,
        no map origin, or no tile over the extent.
    """
    import sqlite3

    from PIL import Image

    from earlybird.io.geo import to_lonlat

    name = str(path)
    if scenario.geo_origin is None:
        raise InputError(f"{name}: a basemap needs the scenario's map origin (geo)")
    try:
        con = sqlite3.connect(f"file:{os.fspath(path)}?mode=ro", uri=True)
        meta = dict(con.execute("SELECT name, value FROM metadata").fetchall())
        zooms = [z for (z,) in con.execute("SELECT DISTINCT zoom_level FROM tiles")]
    except sqlite3.Error as exc:
        raise InputError(f"{name}: not an MBTiles archive ({exc})") from None
    fmt = str(meta.get("format", "png")).lower()
    if fmt in ("pbf", "mvt"):
        raise InputError(f"{name}: vector tiles ({fmt}) are not drawn: give a raster MBTiles "
                         "(png, jpg or webp)")
    if not zooms:
        raise InputError(f"{name}: the archive has no tile")
    x0, y0, x1, y1 = extent
    width = max(16, min(int(width_px), MAX_PICTURE_PX))
    height = max(16, min(int(round(width * (y1 - y0) / max(x1 - x0, 1e-9))), MAX_PICTURE_PX))
    metres = (x1 - x0) / width
    lat0 = scenario.geo_origin[1]
    fine = [z for z in sorted(zooms)
            if 156543.03392 * math.cos(math.radians(lat0)) / 2 ** z <= metres]
    zoom = fine[0] if fine else max(zooms)
    # every output pixel's centre: planar -> lon/lat -> the zoom's global pixel
    px, py = np.meshgrid(x0 + (np.arange(width) + 0.5) * metres,
                         y1 - (np.arange(height) + 0.5) * (y1 - y0) / height)
    lonlat = to_lonlat(scenario, np.column_stack([px.ravel(), py.ravel()]))
    scale = 256 * 2 ** zoom
    gx = (lonlat[:, 0] + 180.0) / 360.0 * scale
    lat = np.radians(np.clip(lonlat[:, 1], -85.05112878, 85.05112878))
    gy = (1 - np.log(np.tan(lat) + 1 / np.cos(lat)) / math.pi) / 2 * scale
    tx, ty = (gx // 256).astype(np.int64), (gy // 256).astype(np.int64)
    out = np.zeros((height * width, 4), dtype=np.uint8)
    found = 0
    for x, y in sorted(set(zip(tx.tolist(), ty.tolist(), strict=True))):
        row = con.execute("SELECT tile_data FROM tiles WHERE zoom_level=? AND tile_column=? "
                          "AND tile_row=?", (zoom, x, 2 ** zoom - 1 - y)).fetchone()
        if row is None:
            continue
        try:
            tile = np.asarray(Image.open(io.BytesIO(row[0])).convert("RGBA").resize((256, 256)))
        except Exception as exc:  # noqa: BLE001 - Pillow's complaint, one line
            raise InputError(f"{name}: tile {zoom}/{x}/{y} cannot be read "
                             f"({type(exc).__name__})") from None
        found += 1
        here = (tx == x) & (ty == y)
        out[here] = tile[(gy[here] - y * 256).astype(int).clip(0, 255),
                         (gx[here] - x * 256).astype(int).clip(0, 255)]
    con.close()
    if not found:
        raise InputError(f"{name}: no tile of zoom {zoom} over the map (lon "
                         f"{lonlat[:, 0].min():.5f}..{lonlat[:, 0].max():.5f}, lat "
                         f"{lonlat[:, 1].min():.5f}..{lonlat[:, 1].max():.5f})")
    return _png(out.reshape(height, width, 4))
