"""Restricted airspace in and out: GeoJSON zones with clearance, and every
export (QGC with fences, WPL, GeoJSON, KML) flying around the zones,
checked with shapely, pymavlink and MAVSDK."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

shapely = pytest.importorskip("shapely")
pytest.importorskip("pyproj")

from earlybird.errors import InputError  # noqa: E402
from earlybird.io.export import export_plan  # noqa: E402
from earlybird.io.geo import read_geojson, scenario_to_geojson, to_lonlat  # noqa: E402
from earlybird.solvers import solve  # noqa: E402
from tests.conftest import mavsdk_import, zoned_scenario  # noqa: E402

ORIGIN = (-3.70, 40.42)


@pytest.fixture(scope="module")
def zoned():
    s = replace(zoned_scenario(4, boundary=True), geo_origin=ORIGIN)
    return s, solve(s, "ils", seed=1).plan


def _planar(s, lonlat):
    """lon/lat back to the scenario's plane (the inverse of to_lonlat)."""
    from earlybird.io.geo import _projection

    forward, _ = _projection(*s.geo_origin)
    lonlat = np.asarray(lonlat, dtype=float)
    x, y = forward.transform(lonlat[:, 0], lonlat[:, 1])
    return np.column_stack([x, y])


def _assert_avoids(s, xy, tol=1e-6):
    """The polyline stays out of every zone and inside the boundary, up to the
    round-off of a lon/lat round trip (1e-6 m; 1 cm for the 8 decimals of
    WPL and KML)."""
    line = shapely.LineString(xy)
    for zone in s.airspace.no_fly:
        assert not line.intersects(zone.geometry.buffer(-tol)), zone.id
    assert s.airspace.boundary_geometry.buffer(tol).covers(line)


def _bends(s, plan):
    return sum(len(s.legs.polyline([s.depot_node(u), *f, s.depot_node(u)])) - len(f) - 2
               for u, _, f in plan.flights())


def test_geojson_flight_lines_bend_around_the_zones(tmp_path, zoned):
    s, plan = zoned
    assert _bends(s, plan) > 0
    (path,) = export_plan(s, plan, "geojson", tmp_path)
    features = json.loads(path.read_text())["features"]
    lines = [f for f in features if f["geometry"]["type"] == "LineString"]
    assert len(lines) == len(plan.flights())
    for f in lines:
        _assert_avoids(s, _planar(s, f["geometry"]["coordinates"]))
    zones = [f for f in features if f["properties"].get("role") == "no-fly"]
    assert [f["properties"]["id"] for f in zones] == ["square", "u"]
    assert all(shapely.geometry.shape(f["geometry"]).is_valid for f in zones)
    assert sum(f["properties"].get("role") == "boundary" for f in features) == 1


def test_qgc_missions_fence_the_zones_and_fly_their_corners(tmp_path, zoned):
    s, plan = zoned
    files = export_plan(s, plan, "qgc", tmp_path)
    corners_total = 0
    for path, (_, _, flight) in zip(files, plan.flights(), strict=True):
        data = json.loads(path.read_text())
        fences = data["geoFence"]["polygons"]
        assert [f["inclusion"] for f in fences] == [False, False, True]
        square = _planar(s, [[lon, lat] for lat, lon in fences[0]["polygon"]])
        assert np.allclose(square, s.airspace.no_fly[0].polygon, atol=1e-6)
        items = data["mission"]["items"]
        assert [i["command"] for i in items[:2]] == [22, 178] and items[-1]["command"] == 20
        waypoints = items[2:-1]
        holds = [w["params"][0] for w in waypoints]
        # targets hold their hover time; corner points hold 0
        assert sum(h > 0 for h in holds) == len(flight)
        corners_total += len(waypoints) - len(flight)
        home = data["mission"]["plannedHomePosition"]
        path_lonlat = [[home[1], home[0]]] + [[w["params"][5], w["params"][4]]
                                              for w in waypoints] + [[home[1], home[0]]]
        _assert_avoids(s, _planar(s, path_lonlat))
    assert corners_total == _bends(s, plan) > 0


def test_wpl_has_the_same_corner_waypoints(tmp_path, zoned):
    from pymavlink import mavwp

    s, plan = zoned
    files = export_plan(s, plan, "wpl", tmp_path)
    total = 0
    for path, (_, _, flight) in zip(files, plan.flights(), strict=True):
        loader = mavwp.MAVWPLoader()
        count = loader.load(str(path))
        wps = [loader.wp(i) for i in range(count)]
        assert [w.command for w in wps][:3] == [16, 22, 178] and wps[-1].command == 20
        total += count - 4 - len(flight)
        route = [[wps[0].y, wps[0].x]] + [[w.y, w.x] for w in wps[3:-1]] + [[wps[0].y, wps[0].x]]
        _assert_avoids(s, _planar(s, route), tol=0.01)
    assert total == _bends(s, plan)


def test_kml_draws_zones_and_bent_flights(tmp_path, zoned):
    fastkml = pytest.importorskip("fastkml")
    s, plan = zoned
    (path,) = export_plan(s, plan, "kml", tmp_path)
    from tests.io.test_export import kml_placemarks

    doc = fastkml.KML.parse(str(path))
    zones = [p for p in kml_placemarks(doc) if type(p.geometry).__name__ == "Polygon"]
    assert len(zones) == 3 and any("no-fly zone u" in (p.name or "") for p in zones)
    import xml.etree.ElementTree as ET

    ns = {"k": "http://www.opengis.net/kml/2.2"}
    for placemark in ET.parse(path).getroot().iter("{http://www.opengis.net/kml/2.2}Placemark"):
        line = placemark.find("k:LineString/k:coordinates", ns)
        if line is not None:
            coords = [[float(v) for v in c.split(",")[:2]] for c in line.text.split()]
            _assert_avoids(s, _planar(s, coords), tol=0.01)


def test_zoned_missions_import_in_mavsdk(tmp_path, zoned):
    pytest.importorskip("mavsdk")
    s, plan = zoned
    out = tmp_path / "missions"
    files = export_plan(s, plan, "qgc", out)
    imported = mavsdk_import(out)
    assert len(imported) == len(files)
    waypoints = sum(len(r["commands"]) - 3 for r in imported)  # TAKEOFF, speed, RTL
    assert waypoints == sum(len(f) for _, _, f in plan.flights()) + _bends(s, plan)


def _geojson(tmp_path, zoned, edit=None, **settings):
    s, _ = zoned
    data = scenario_to_geojson(s)
    data["earlybird"].update(settings)
    if edit:
        edit(data["features"])
    path = tmp_path / "area.geojson"
    path.write_text(json.dumps(data))
    return path


def test_geojson_round_trip_keeps_the_buffered_zones(tmp_path, zoned):
    s, _ = zoned
    back = read_geojson(_geojson(tmp_path, zoned))
    assert [z.id for z in back.airspace.no_fly] == ["square", "u"]
    original = shapely.Polygon(to_lonlat(s, s.airspace.no_fly[1].polygon))
    again = shapely.Polygon(to_lonlat(back, back.airspace.no_fly[1].polygon))
    assert again.symmetric_difference(original).area < 1e-14  # clearance_m 0: as written


def test_clearance_grows_zones_and_shrinks_the_boundary(tmp_path, zoned):
    s, _ = zoned
    plain = read_geojson(_geojson(tmp_path, zoned))
    buffered = read_geojson(_geojson(tmp_path, zoned, clearance_m=3.0))
    for a, b in zip(plain.airspace.no_fly, buffered.airspace.no_fly, strict=True):
        # every point of the original zone is at least 3 m inside the buffered one
        assert b.geometry.buffer(-3.0 + 1e-6).covers(a.geometry)
        assert b.geometry.area < a.geometry.buffer(3.0 * 1.5).area  # mitred, not wild
    assert plain.airspace.boundary_geometry.buffer(-3.0 + 1e-6).covers(
        buffered.airspace.boundary_geometry.buffer(-1e-6))
    assert buffered.airspace.boundary_geometry.area < plain.airspace.boundary_geometry.area


def _make_second_boundary(features):
    features.append(json.loads(json.dumps(next(
        f for f in features if f["properties"].get("role") == "boundary"))))


def _make_bow_tie(features):
    zone = next(f for f in features if f["properties"].get("role") == "no-fly")
    ring = zone["geometry"]["coordinates"][0]
    ring[1], ring[2] = ring[2], ring[1]  # a, c, b, d: the edges a-c and b-d cross


@pytest.mark.parametrize(("edit", "message"), [
    (_make_second_boundary, r"area.geojson: features\[\d+\]: a second boundary"),
    (lambda fs: next(f for f in fs if f["properties"].get("role") == "boundary").update(
        geometry={"type": "LineString", "coordinates": [[0, 0], [1, 1]]}),
     r"geometry must be a Polygon or MultiPolygon, got 'LineString'"),
    (_make_bow_tie, r"features\[\d+\] \(square\): no_fly\[square\].polygon: the ring is not "
                    r"simple \(self-intersection at"),
    (lambda fs: next(f for f in fs if f["properties"].get("role") == "no-fly")[
        "geometry"]["coordinates"][0].__setitem__(1, [float("inf"), 0]),
     r"\(square\): polygon 0 ring 0: position must be \[lon, lat\] in range"),
])
def test_bad_geojson_airspace_is_one_line(tmp_path, zoned, edit, message):
    with pytest.raises(InputError, match=message) as info:
        read_geojson(_geojson(tmp_path, zoned, edit=edit))
    assert "\n" not in str(info.value)


def test_negative_clearance_is_refused(tmp_path, zoned):
    with pytest.raises(InputError, match=r"clearance_m: expected a number >= 0, got -1"):
        read_geojson(_geojson(tmp_path, zoned, clearance_m=-1))


def test_report_and_plot_draw_zones_and_bent_flights(zoned):
    from matplotlib.patches import PathPatch

    from earlybird.plotting._figure import new_figure
    from earlybird.plotting.flights import plot_flights
    from earlybird.report.html import plan_report_html

    s, plan = zoned
    page = plan_report_html(s, plan)
    data = json.loads(page.split('<script id="data" type="application/json">')[1]
                      .split("</script>")[0])
    assert [z["id"] for z in data["zones"]] == ["square", "u"] and data["boundary"]
    stops = sum(len(f) + 2 for _, _, f in plan.flights())
    assert sum(len(f["path"]) for f in data["flights"]) == stops + _bends(s, plan)
    ax = new_figure().subplots()
    plot_flights(s, plan, ax=ax)
    assert sum(isinstance(p, PathPatch) for p in ax.patches) == len(s.airspace.no_fly)
    drawn = sum(len(line.get_xdata()) for line in ax.lines) - len(s.airspace.boundary) - 1
    assert drawn == stops + _bends(s, plan)
