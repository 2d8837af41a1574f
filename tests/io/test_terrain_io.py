"""Terrain in and out: a DEM resampled into the scenario (any CRS), and
missions that fly at the ground + agl_m, checked against the DEM by
sampling every exported segment, and imported with MAVSDK and pymavlink."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio")
pytest.importorskip("pyproj")

from earlybird.check import check_plan  # noqa: E402
from earlybird.errors import InputError  # noqa: E402
from earlybird.io.export import MAV_FRAME_GLOBAL, export_plan  # noqa: E402
from earlybird.io.geo import read_geojson, to_lonlat  # noqa: E402
from earlybird.solvers import solve  # noqa: E402
from tests.conftest import mavsdk_import  # noqa: E402

EXAMPLE = Path(__file__).parents[2] / "examples" / "terrain"


def _write_plane_dem(path: Path, crs: str, bounds, a: float, bx: float, by: float,
                     size: int = 120, nodata_at=None) -> None:
    """A DEM of the plane a + bx * X + by * Y in ``crs``'s own coordinates."""
    from rasterio.transform import from_bounds

    x0, y0, x1, y1 = bounds
    transform = from_bounds(x0, y0, x1, y1, size, size)
    cols, rows = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)
    xs, ys = rasterio.transform.xy(transform, rows.ravel() - 0.5, cols.ravel() - 0.5)
    heights = (a + bx * np.asarray(xs) + by * np.asarray(ys)).reshape(size, size)
    if nodata_at is not None:
        heights[nodata_at] = -9999.0
    with rasterio.open(path, "w", driver="GTiff", width=size, height=size, count=1,
                       dtype="float32", crs=crs, transform=transform, nodata=-9999.0) as dst:
        dst.write(heights.astype("float32"), 1)


def _map(tmp_path: Path, settings: dict, at: tuple[float, float] = (9.0, 45.0)
         ) -> tuple[Path, Path]:
    lon0, lat0 = at
    feats = [{"type": "Feature", "properties": {"role": "depot", "id": "d", "battery": 9000,
                                                "speed_mps": 10},
              "geometry": {"type": "Point", "coordinates": [lon0, lat0]}}]
    for k, (dlon, dlat) in enumerate([(0.01, 0.005), (-0.005, 0.01), (0.005, -0.004)]):
        lon, lat = lon0 + dlon, lat0 + dlat
        feats.append({"type": "Feature", "properties": {"role": "target", "id": f"t{k}"},
                      "geometry": {"type": "Point", "coordinates": [lon, lat]}})
    geo = tmp_path / "map.geojson"
    geo.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    conf = tmp_path / "settings.json"
    conf.write_text(json.dumps({"rounds": 2, **settings}))
    return geo, conf


def test_a_dem_in_another_crs_is_resampled_onto_the_scenario_grid(tmp_path):
    from pyproj import Transformer

    utm = "EPSG:32632"  # UTM 32N: the map lies in it
    to_utm = Transformer.from_crs("EPSG:4326", utm, always_xy=True)
    (ex0, ex1), (ny0, ny1) = to_utm.transform([8.96, 9.04], [44.97, 45.03])
    _write_plane_dem(tmp_path / "dem.tif", utm, (ex0, ny0, ex1, ny1), 100.0, 0.01, -0.02)
    geo, conf = _map(tmp_path, {"terrain": "dem.tif", "agl_m": 40.0, "terrain_cell_m": 50.0})
    s = read_geojson(geo, json.loads(conf.read_text()) | {"terrain": str(tmp_path / "dem.tif")})
    assert s.terrain is not None and s.terrain.cell_m == 50.0 and s.terrain.agl_m == 40.0
    # the ground of the scenario is the plane, at any point of the map
    pts = np.random.default_rng(0).uniform(-500, 500, size=(50, 2))
    lonlat = to_lonlat(s, pts)
    e, n = to_utm.transform(lonlat[:, 0], lonlat[:, 1])
    truth = 100.0 + 0.01 * np.asarray(e) - 0.02 * np.asarray(n)
    assert np.allclose(s.terrain.ground(pts), truth, atol=0.05)


def test_an_srtm_tile_is_read_by_its_name(tmp_path):
    """SRTM .hgt (3 arc-seconds: 1201 x 1201 big-endian int16, the tile's
    place in its name), as GDAL reads it."""
    lat = np.linspace(46.0, 45.0, 1201)[:, None]  # rows from the north
    lon = np.linspace(9.0, 10.0, 1201)[None, :]
    heights = (300.0 + 400.0 * (lon - 9.0) + 100.0 * (lat - 45.0)).astype(">i2")
    heights.tofile(tmp_path / "N45E009.hgt")
    geo, conf = _map(tmp_path, {"terrain": "N45E009.hgt", "agl_m": 30}, at=(9.5, 45.5))
    from earlybird.io.geo import load_settings

    s = read_geojson(geo, load_settings(conf))
    lonlat = to_lonlat(s, s.target_xy)
    truth = 300.0 + 400.0 * (lonlat[:, 0] - 9.0) + 100.0 * (lonlat[:, 1] - 45.0)
    assert np.allclose(s.terrain.ground(s.target_xy), truth, atol=1.0)  # whole metres
    assert 80.0 < s.terrain.cell_m < 95.0  # the tile's own resolution, in metres


def test_dem_settings_and_bad_rasters_are_one_line_errors(tmp_path):
    from earlybird.io.geo import load_settings

    _write_plane_dem(tmp_path / "dem.tif", "EPSG:4326", (8.99, 44.99, 9.02, 45.02), 200.0,
                     0.0, 0.0)
    cases = [
        ({"terrain": "dem.tif"}, "terrain needs agl_m"),
        ({"agl_m": 50}, "agl_m needs terrain"),
        ({"terrain": "dem.tif", "agl_m": 50, "altitude_m": 60}, "agl_m 50 and altitude_m 60 "
                                                                "differ"),
        ({"terrain": "missing.tif", "agl_m": 50}, "missing.tif: cannot read this raster"),
        ({"terrain": "dem.tif", "agl_m": 50, "terrain_cell_m": -3}, "terrain_cell_m: expected "
                                                                    "a number > 0"),
        # the map reaches 44.996 and 8.995: beyond a raster of 44.99.. that starts at 8.99? no:
        ({"terrain": "small.tif", "agl_m": 50}, "no ground height at"),
    ]
    _write_plane_dem(tmp_path / "small.tif", "EPSG:4326", (9.0, 45.0, 9.02, 45.02), 200.0,
                     0.0, 0.0)
    for settings, message in cases:
        geo, conf = _map(tmp_path, settings)
        with pytest.raises(InputError, match=message) as caught:
            read_geojson(geo, load_settings(conf))
        text = str(caught.value)
        assert "\n" not in text and ("settings.json" in text or ".tif" in text), text
    # no data inside the map: named with where it is
    _write_plane_dem(tmp_path / "void.tif", "EPSG:4326", (8.97, 44.97, 9.03, 45.03), 200.0,
                     0.0, 0.0, nodata_at=(slice(50, 60), slice(55, 65)))
    geo, conf = _map(tmp_path, {"terrain": "void.tif", "agl_m": 50})
    with pytest.raises(InputError, match=r"void.tif: no ground height at [\d,]+ of the .* "
                                         r"samples over the map \(lon 8\.99.*the raster covers"):
        read_geojson(geo, load_settings(conf))


def test_the_server_never_opens_a_dem_path_from_an_upload():
    from earlybird.io.geo import scenario_from_geojson

    data = {"type": "FeatureCollection", "features": [], "earlybird": {"terrain": "/etc/passwd",
                                                                       "agl_m": 50}}
    with pytest.raises(InputError, match="terrain: a file name is not read here"):
        scenario_from_geojson(data, "scenario", files=False)


@pytest.fixture(scope="module")
def hills(tmp_path_factory):
    """The bundled example (a real DEM), planned."""
    folder = tmp_path_factory.mktemp("hills")
    for name in ("hills.geojson", "hills.toml", "dem.tif"):
        shutil.copy(EXAMPLE / name, folder / name)
    from earlybird.io.geo import load_settings

    s = read_geojson(folder / "hills.geojson", load_settings(folder / "hills.toml"))
    return s, solve(s, "ils", seed=0, iterations=300, time_limit=30).plan


def _segments_above_ground(s, points_amsl, tolerance):
    """Every segment between consecutive (x, y, z) points, sampled at the DEM's
    cell size: z stays within the tolerance of ground + agl_m, never lower."""
    t = s.terrain
    worst = np.inf
    for (x0, y0, z0), (x1, y1, z1) in zip(points_amsl[:-1], points_amsl[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(x1 - x0, y1 - y0) / t.cell_m)))
        f = np.arange(n + 1) / n
        ground = t.ground(np.column_stack([x0 + f * (x1 - x0), y0 + f * (y1 - y0)]))
        height = z0 + f * (z1 - z0) - ground
        assert np.all(np.abs(height - t.agl_m) <= tolerance + 1e-6), height
        worst = min(worst, float(height.min()))
    return worst


def test_qgc_missions_over_terrain_fly_at_the_ground_plus_agl(tmp_path, hills):
    from earlybird.io.geo import _projection

    s, plan = hills
    assert check_plan(s, plan).ok
    files = export_plan(s, plan, "qgc", tmp_path / "qgc")
    forward, _ = _projection(*s.geo_origin)
    lowest = np.inf
    for path, (u, _, _) in zip(files, plan.flights(), strict=True):
        mission = json.loads(path.read_text())["mission"]
        items = mission["items"]
        home = mission["plannedHomePosition"]
        assert home[2] == pytest.approx(float(s.terrain.ground(s.depot_xy[u])))
        flown = [i for i in items if i["command"] in (16, 22)]
        assert all(i["frame"] == MAV_FRAME_GLOBAL and i["AltitudeMode"] == 2 for i in flown)
        lat = np.array([i["params"][4] for i in flown])
        lon = np.array([i["params"][5] for i in flown])
        x, y = forward.transform(lon, lat)
        z = np.array([i["params"][6] for i in flown])
        # every waypoint at the DEM + agl_m (within 5 m: exactly, to round-off)
        assert np.allclose(z, s.terrain.ground(np.column_stack([x, y])) + s.terrain.agl_m,
                           atol=1e-3)
        # the flight leaves from and comes back over its depot at agl_m
        assert np.hypot(x[0] - s.depot_xy[u][0], y[0] - s.depot_xy[u][1]) < 0.01
        assert np.hypot(x[-1] - s.depot_xy[u][0], y[-1] - s.depot_xy[u][1]) < 0.01
        assert items[-1]["command"] == 20
        lowest = min(lowest, _segments_above_ground(s, np.column_stack([x, y, z]), 5.0))
    assert lowest >= s.terrain.agl_m - 5.0 - 1e-6
    # a tighter tolerance: more waypoints, still above
    tight = export_plan(s, plan, "qgc", tmp_path / "tight", terrain_tolerance_m=1.0)
    count = sum(len(json.loads(p.read_text())["mission"]["items"]) for p in tight)
    assert count > sum(len(json.loads(p.read_text())["mission"]["items"]) for p in files)
    with pytest.raises(ValueError, match="--altitude: 80 m, but over terrain"):
        export_plan(s, plan, "qgc", tmp_path / "bad", altitude_m=80.0)


def test_terrain_missions_import_in_mavsdk_and_pymavlink(tmp_path, hills):
    pytest.importorskip("mavsdk")
    from pymavlink import mavwp

    s, plan = hills
    files = export_plan(s, plan, "qgc", tmp_path / "qgc")
    imported = mavsdk_import(tmp_path / "qgc")
    assert len(imported) == len(files)
    for record, path in zip(imported, files, strict=True):
        items = json.loads(path.read_text())["mission"]["items"]
        assert record["commands"] == [i["command"] for i in items]
        assert [f for c, f in zip(record["commands"], record["frames"], strict=True)
                if c == 16] == [0] * sum(i["command"] == 16 for i in items)
        z = [xyz[2] for c, xyz in zip(record["commands"], record["xyz"], strict=True) if c == 16]
        assert z == pytest.approx([i["params"][6] for i in items if i["command"] == 16],
                                  abs=1e-3)
    terrain = export_plan(s, plan, "wpl", tmp_path / "wpl", terrain_frame="terrain")
    for path in terrain:
        loader = mavwp.MAVWPLoader()
        count = loader.load(str(path))
        wps = [loader.wp(i) for i in range(count)]
        flown = [w for w in wps[1:] if w.command in (16, 22)]
        assert {w.frame for w in flown} == {10}
        assert all(w.z == pytest.approx(s.terrain.agl_m) for w in flown)
        assert wps[0].z == pytest.approx(float(s.terrain.ground(s.depot_xy[0])), abs=50)


def test_kml_and_geojson_fly_their_lines_above_sea_level_along_the_ground(tmp_path, hills):
    import xml.etree.ElementTree as ET

    from earlybird.io.geo import _projection

    s, plan = hills
    forward, _ = _projection(*s.geo_origin)
    (kml,) = export_plan(s, plan, "kml", tmp_path)
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    lines = list(ET.parse(kml).getroot().iter("{http://www.opengis.net/kml/2.2}LineString"))
    assert len(lines) == len(plan.flights())
    for line in lines:
        assert line.find("k:altitudeMode", ns).text == "absolute"
        pts = np.array([[float(v) for v in c.split(",")]
                        for c in line.find("k:coordinates", ns).text.split()])
        x, y = forward.transform(pts[1:-1, 0], pts[1:-1, 1])
        ground = s.terrain.ground(np.column_stack([x, y]))
        assert np.allclose(pts[1:-1, 2] - ground, s.terrain.agl_m, atol=0.02)
        assert pts[0, 2] == pytest.approx(pts[1, 2] - s.terrain.agl_m, abs=0.02)  # take-off
    (geo,) = export_plan(s, plan, "geojson", tmp_path / "g")
    flights = [f for f in json.loads(geo.read_text())["features"]
               if f["geometry"]["type"] == "LineString"]
    assert all(len(c) == 3 for f in flights for c in f["geometry"]["coordinates"])


def test_convert_with_bad_terrain_settings_exits_2_in_one_line(tmp_path, capsys):
    from earlybird.cli import main

    _write_plane_dem(tmp_path / "dem.tif", "EPSG:4326", (8.97, 44.97, 9.03, 45.03), 200.0,
                     0.0, 0.0)
    for settings, message in (({"terrain": "dem.tif"}, "terrain needs agl_m"),
                              ({"terrain": "nope.tif", "agl_m": 40}, "nope.tif: cannot read")):
        geo, conf = _map(tmp_path, settings)
        assert main(["convert", "--from", "geojson", str(geo), "--settings", str(conf), "-o",
                     str(tmp_path / "out.json")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and message in err, err
    assert not (tmp_path / "out.json").exists()
