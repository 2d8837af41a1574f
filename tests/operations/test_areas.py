"""Search areas split into inspection points: coverage, lattice size, lanes,
values, airspace, bad input (issue 25, first part)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from earlybird.cli import main
from earlybird.errors import InputError
from earlybird.io.formats import scenario_from_dict, scenario_to_dict
from earlybird.model.generate import generate_scenario

shapely = pytest.importorskip("shapely")


def _with(areas, no_fly=None, targets=5):
    data = scenario_to_dict(generate_scenario("fig1", seed=1, targets=targets, rounds=3))
    data["areas"] = areas
    if no_fly:
        data["no_fly"] = no_fly
    return scenario_from_dict(data, "s.json")


def _rotated(cx, cy, length, width, degrees):
    a = math.radians(degrees)
    u, v = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    c = np.array([cx, cy])
    return [list(c + su * length / 2 * u + sv * width / 2 * v)
            for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def test_points_cover_the_area_with_few_points_and_share_its_value():
    from earlybird.operations.areas import coverage, derive_points

    s = _with([{"id": "a", "polygon": [[0, 0], [600, 0], [600, 400], [0, 400]],
                "value": 10.0, "footprint_m": 40.0}])
    derived, report = derive_points(s)
    points = [t for t in derived.targets if t.area == "a"]
    assert report[0].points == len(points) <= 1.3 * report[0].ideal
    assert coverage(derived, "a") >= 0.995
    assert sum(t.value for t in points) == pytest.approx(10.0)
    assert all(t.radius_m == 20.0 for t in points)
    assert len(derived.targets) == len(s.targets) + len(points)  # the point targets stay


def test_lanes_follow_the_longest_side():
    from earlybird.operations.areas import derive_points, lane_angle

    polygon = _rotated(500, 500, 1200, 300, 30.0)
    s = _with([{"id": "strip", "polygon": polygon, "value": 1.0, "footprint_m": 50.0}])
    assert math.degrees(lane_angle(s.areas[0].geometry)) % 180 == pytest.approx(30.0, abs=1e-6)
    derived, _ = derive_points(s)
    xy = np.array([t.xy for t in derived.targets if t.area == "strip"])
    # consecutive points (lane after lane, boustrophedon) step along the strip's direction
    steps = np.diff(xy, axis=0)
    angles = np.degrees(np.arctan2(steps[:, 1], steps[:, 0])) % 180
    along = np.isclose(angles, 30.0, atol=0.01) & np.isclose(np.hypot(*steps.T),
                                                              math.sqrt(3) * 25.0, rtol=1e-3)
    assert along.mean() > 0.8


def test_no_point_in_a_no_fly_zone_and_the_rest_still_covered():
    from earlybird.operations.areas import coverage, derive_points

    zone = {"id": "z1", "polygon": [[180, 130], [430, 150], [400, 330], [200, 300]]}
    s = _with([{"id": "a", "polygon": [[0, 0], [600, 0], [600, 400], [0, 400]],
                "value": 5.0, "footprint_m": 30.0}], no_fly=[zone])
    derived, _ = derive_points(s)
    points = [i for i, t in enumerate(derived.targets) if t.area == "a"]
    assert not [i for i in points if i in derived.blocked_targets]
    assert coverage(derived, "a") >= 0.995
    assert sum(derived.targets[i].value for i in points) == pytest.approx(5.0)


def test_derived_points_are_ordinary_targets_for_every_tool(tmp_path):
    from earlybird.check import check_plan
    from earlybird.operations.areas import derive_points
    from earlybird.solvers import solve

    s = _with([{"id": "a", "polygon": [[100, 100], [400, 100], [400, 250], [100, 250]],
                "value": 3.0, "footprint_m": 60.0, "hover_s": 1.0}])
    derived, _ = derive_points(s)
    again = scenario_from_dict(json.loads(json.dumps(scenario_to_dict(derived))))
    assert again.targets == derived.targets and again.areas == derived.areas
    plain = scenario_to_dict(derived)
    del plain["areas"]  # a tool that ignores the keys still has a valid scenario
    assert scenario_from_dict(plain).num_targets == derived.num_targets
    for method in ("gap", "ils"):
        assert check_plan(derived, solve(derived, method, seed=0).plan).ok
    # deriving again replaces the points, it does not add more
    twice, _ = derive_points(derived)
    assert twice.targets == derived.targets


def test_an_area_smaller_than_one_footprint_is_one_point():
    from earlybird.operations.areas import derive_points

    s = _with([{"id": "tiny", "polygon": [[10, 10], [25, 10], [25, 22]], "value": 2.0,
                "footprint_m": 40.0}])
    derived, report = derive_points(s)
    points = [t for t in derived.targets if t.area == "tiny"]
    assert len(points) == 1 and points[0].value == 2.0 and "one point" in report[0].notes[0]


def test_an_area_inside_a_no_fly_zone_has_nothing_to_inspect():
    from earlybird.operations.areas import derive_points

    s = _with([{"id": "a", "polygon": [[10, 10], [50, 10], [50, 50], [10, 50]], "value": 1.0,
                "footprint_m": 10.0}],
              no_fly=[{"id": "z", "polygon": [[0, 0], [100, 0], [100, 100], [0, 100]]}])
    with pytest.raises(InputError, match=r"areas\[a\]: nothing to inspect"):
        derive_points(s)


@pytest.mark.parametrize("area, message", [
    ({"id": "a", "polygon": [[0, 0], [10, 10], [10, 0], [0, 10]], "value": 1.0,
      "footprint_m": 5.0}, "areas[a].polygon: the ring is not simple (self-intersection at"),
    ({"id": "a", "polygon": [[0, 0], [10, 0], [10, 10]], "value": 1.0, "footprint_m": 0.0},
     "areas[a].footprint_m: must be a number > 0, got 0"),
    ({"id": "a", "polygon": [[0, 0], [10, 0], [10, 10]], "value": -1.0, "footprint_m": 5.0},
     "areas[a].value: must be a number >= 0"),
    ({"id": "a", "polygon": [[0, 0], [10, 0]], "value": 1.0, "footprint_m": 5.0},
     "a ring needs at least 3 distinct vertices"),
    ({"polygon": [[0, 0], [10, 0], [10, 10]], "value": 1.0, "footprint_m": 5.0},
     "areas[0]: missing key 'id'"),
])
def test_bad_areas_are_one_line(area, message):
    with pytest.raises(InputError) as err:
        _with([area])
    assert message in str(err.value) and "\n" not in str(err.value)


def test_more_points_than_the_limits_allow_is_refused_at_once():
    from earlybird.operations.areas import derive_points

    s = _with([{"id": "huge", "polygon": [[0, 0], [1e6, 0], [1e6, 1e6], [0, 1e6]],
                "value": 1.0, "footprint_m": 10.0}])
    with pytest.raises(InputError, match=r"areas: about [\d,]+ inspection points"):
        derive_points(s)


def test_the_areas_command(tmp_path, capsys):
    s = _with([{"id": "a", "polygon": [[0, 0], [300, 0], [300, 300], [0, 300]],
                "value": 1.0, "footprint_m": 40.0}])
    path, out = tmp_path / "s.json", tmp_path / "p.json"
    path.write_text(json.dumps(scenario_to_dict(s)))
    assert main(["areas", str(path), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "area a:" in printed and "discs cover 100.00 %" in printed
    assert any(t.get("area") == "a" for t in json.loads(out.read_text())["targets"])
    calm = tmp_path / "none.json"
    calm.write_text(json.dumps(scenario_to_dict(generate_scenario("fig1", seed=1))))
    assert main(["areas", str(calm), "-o", str(out)]) == 2
    assert "has no search areas" in capsys.readouterr().err


def test_timeline_says_when_each_area_is_half_and_fully_seen():
    from earlybird.model.timeline import area_progress, timeline_text
    from earlybird.operations.areas import derive_points
    from earlybird.solvers import solve

    s = _with([{"id": "a", "polygon": [[0, 0], [500, 0], [500, 300], [0, 300]],
                "value": 4.0, "footprint_m": 40.0}])
    derived, _ = derive_points(s)
    plan = solve(derived, "gap").plan
    half, full = area_progress(derived, plan)
    points = [i for i, t in enumerate(derived.targets) if t.area == "a"]
    from earlybird.model.metrics import inspection_rounds

    tau = inspection_rounds(derived, plan.tours)[points]
    value = np.array([derived.targets[i].value for i in points])

    def first_round(share: float) -> int | None:  # the oracle: rounds counted up
        for k in range(1, derived.rounds + 1):
            if value[tau <= k].sum() >= share * value.sum() - 1e-9:
                return k
        return None

    assert (half.round, full.round) == (first_round(0.5), first_round(1.0))
    assert full.round is not None  # gap sees all of this small area within the rounds
    assert half.round is not None and half.round <= (full.round or derived.rounds + 1)
    assert half.time_s <= (full.time_s if full.time_s is not None else float("inf"))
    assert "area a: 50 % of its value seen: round" in timeline_text(derived, plan)


def test_a_probability_map_splits_the_value_instead_of_the_surface(tmp_path, capsys):
    s = _with([{"id": "a", "polygon": [[0, 0], [400, 0], [400, 200], [0, 200]],
                "value": 10.0, "footprint_m": 40.0}])
    cells = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"value": 9.0},
         "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [200, 0], [200, 200],
                                                          [0, 200], [0, 0]]]}},
        {"type": "Feature", "properties": {"value": 1.0},
         "geometry": {"type": "Polygon", "coordinates": [[[200, 0], [400, 0], [400, 200],
                                                          [200, 200], [200, 0]]]}}]}
    path, prio, out = tmp_path / "s.json", tmp_path / "p.geojson", tmp_path / "o.json"
    path.write_text(json.dumps(scenario_to_dict(s)))
    prio.write_text(json.dumps(cells))
    assert main(["areas", str(path), "--priority", str(prio), "-o", str(out)]) == 0
    points = [t for t in json.loads(out.read_text())["targets"] if t.get("area") == "a"]
    west = sum(t["value"] for t in points if t["xy"][0] < 200)
    assert sum(t["value"] for t in points) == pytest.approx(10.0)
    assert west == pytest.approx(9.0, abs=0.3)  # cells straddling x = 200 share both
    cells["features"][0]["properties"]["value"] = -1
    prio.write_text(json.dumps(cells))
    assert main(["areas", str(path), "--priority", str(prio), "-o", str(out)]) == 2
    assert "features[0]: value: expected a number >= 0" in capsys.readouterr().err


def test_a_geotiff_probability_raster_splits_the_value(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    from earlybird.operations.areas import derive_points, read_priority

    s = _with([{"id": "a", "polygon": [[-300, -200], [300, -200], [300, 200], [-300, 200]],
                "value": 10.0, "footprint_m": 40.0}])
    from dataclasses import replace

    s = replace(s, geo_origin=(8.54, 47.37))
    # a lon/lat raster over the area: 4 in its east half, 1 in its west half
    lon0, lat0, step = 8.54 - 0.01, 47.37 + 0.01, 0.0002
    band = np.ones((100, 100), dtype="float32")
    band[:, 50:] = 4.0
    tif = tmp_path / "p.tif"
    with rasterio.open(tif, "w", driver="GTiff", height=100, width=100, count=1,
                       dtype="float32", crs="EPSG:4326",
                       transform=from_origin(lon0, lat0, step, step)) as dst:
        dst.write(band, 1)
    derived, _ = derive_points(s, read_priority(str(tif), s))
    points = [t for t in derived.targets if t.area == "a"]
    east = sum(t.value for t in points if t.xy[0] > 0)
    assert sum(t.value for t in points) == pytest.approx(10.0)
    assert east == pytest.approx(8.0, abs=0.3)  # 4 : 1 by surface halves
    planar = replace(s, geo_origin=None)
    with pytest.raises(InputError, match="needs the scenario's map origin"):
        read_priority(str(tif), planar)


@pytest.mark.parametrize("seed", range(8))
def test_coverage_on_random_polygons_with_holes_and_zones(seed):
    """Property: whatever the polygon, hole and zone, the discs cover >= 99.5 %
    of the area minus the zone, no point lies in the zone, and the values add
    up to the area's."""
    from earlybird.operations.areas import coverage, derive_points

    rng = np.random.default_rng(seed)
    # angles at most 2 x 2 pi / 14 apart: every edge stays >= 180 m from the
    # centre, so the hole (corners within 128 m of it) is always inside
    angles = np.linspace(0, 2 * np.pi, 14, endpoint=False) + rng.uniform(0, 0.35, 14)
    radii = rng.uniform(200, 500, 14)
    ring = np.column_stack([500 + radii * np.cos(angles), 500 + radii * np.sin(angles)])
    hole = (500 + np.array([[-60, -60], [60, -60], [60, 60], [-60, 60]])
            * rng.uniform(0.5, 1.5)).tolist()
    cx, cy = rng.uniform(300, 700, 2)
    zone = [[cx - 90, cy - 70], [cx + 110, cy - 50], [cx + 70, cy + 90], [cx - 80, cy + 60]]
    footprint = float(rng.uniform(30, 90))
    s = _with([{"id": "a", "polygon": ring.round(2).tolist(), "holes": [hole],
                "value": 3.0, "footprint_m": footprint}],
              no_fly=[{"id": "z", "polygon": zone}])
    derived, report = derive_points(s)
    points = [i for i, t in enumerate(derived.targets) if t.area == "a"]
    assert coverage(derived, "a") >= 0.995
    assert not [i for i in points if i in derived.blocked_targets]
    assert sum(derived.targets[i].value for i in points) == pytest.approx(3.0)
    # the ideal count ignores the edges: allow one cell per lattice step of the perimeter
    region = s.areas[0].geometry.difference(s.airspace.zones)
    edge_cells = region.length / (3 ** 0.5 * footprint / 2)
    assert report[0].points <= 1.3 * report[0].ideal + edge_cells


def test_maps_shade_areas_darker_where_they_hold_more_value_per_square_metre():
    import re
    import xml.etree.ElementTree as ET

    from earlybird.io.export import plan_kml
    from earlybird.model.areas import SHADE_RANGE, shading
    from earlybird.operations.areas import derive_points
    from earlybird.report.html import plan_report_html
    from earlybird.solvers import solve

    square = [[0, 0], [200, 0], [200, 200], [0, 200]]
    s = _with([{"id": "low", "polygon": square, "value": 1.0, "footprint_m": 50.0},
               {"id": "high", "polygon": [[x + 400, y] for x, y in square], "value": 5.0,
                "footprint_m": 50.0},
               {"id": "mid", "polygon": [[x, y + 400] for x, y in square], "value": 3.0,
                "footprint_m": 50.0}])
    low, high, mid = shading(s.areas)
    assert (low, high) == pytest.approx(SHADE_RANGE) and low < mid < high
    assert shading(s.areas[:1]) == [SHADE_RANGE[0]]  # one area: nothing to compare
    derived, _ = derive_points(s)
    from dataclasses import replace

    derived = replace(derived, geo_origin=(8.54, 47.37))
    plan = solve(derived, "gap").plan
    kml = ET.fromstring(plan_kml(derived, plan))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    fill = {st.get("id"): int(st.find("k:PolyStyle/k:color", ns).text[:2], 16)
            for st in kml.iter("{http://www.opengis.net/kml/2.2}Style")
            if st.get("id", "").startswith("area")}
    used = {pm.find("k:name", ns).text: pm.find("k:styleUrl", ns).text[1:]
            for pm in kml.iter("{http://www.opengis.net/kml/2.2}Placemark")
            if pm.find("k:name", ns).text.startswith("area ")}
    alpha = {name: fill[style] for name, style in used.items()}
    assert alpha["area low"] < alpha["area mid"] < alpha["area high"]
    page = plan_report_html(derived, plan)
    opacities = [float(x) for x in re.findall(r'"opacity":([0-9.]+)', page)]
    assert opacities == pytest.approx([low, high, mid], abs=1e-3)


def test_a_strip_narrower_than_a_footprint_is_one_lane():
    # 30 m x 1500 m at a 40 m footprint: one lane whose discs span the width,
    # points 2 sqrt(20^2 - 15^2) = 26.5 m apart (57), not three lattice lanes
    from earlybird.operations.areas import coverage, derive_points

    for degrees in (0.0, 37.0):
        s = _with([{"id": "a", "polygon": _rotated(500, 500, 1500, 30, degrees), "value": 1.0,
                    "footprint_m": 40.0}])
        derived, report = derive_points(s)
        points = np.array([t.xy for t in derived.targets if t.area == "a"])
        assert report[0].points == len(points) <= 58
        assert coverage(derived, "a") >= 0.999
        gaps = np.hypot(*np.diff(points, axis=0).T)
        assert gaps.min() > 20.0  # no two points a hair apart


def test_a_raster_is_read_over_the_areas_only_and_coarsened_to_a_size(tmp_path, monkeypatch):
    rasterio = pytest.importorskip("rasterio")
    from dataclasses import replace

    from rasterio.transform import from_origin

    from earlybird.operations import areas as module
    from earlybird.operations.areas import derive_points, read_priority

    s = replace(_with([{"id": "a", "polygon": [[-300, -200], [300, -200], [300, 200],
                                               [-300, 200]], "value": 10.0,
                        "footprint_m": 40.0}]), geo_origin=(8.54, 47.37))
    # a raster ten times wider than the area: 4 in the area's east half, 1 in its
    # west, and 1e6 far outside it (never read)
    lon0, lat0, step = 8.54 - 0.1, 47.37 + 0.1, 0.0002
    band = np.full((1000, 1000), 1e6, dtype="float32")
    band[400:600, 400:600] = 1.0
    band[400:600, 500:600] = 4.0
    tif = tmp_path / "p.tif"
    with rasterio.open(tif, "w", driver="GTiff", height=1000, width=1000, count=1,
                       dtype="float32", crs="EPSG:4326",
                       transform=from_origin(lon0, lat0, step, step)) as dst:
        dst.write(band, 1)
    read: list = []
    original = rasterio.io.DatasetReader.read

    def spy(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        read.append(out.shape)
        return out

    monkeypatch.setattr(rasterio.io.DatasetReader, "read", spy)
    monkeypatch.setattr(module, "MAX_RASTER_CELLS", 400)  # 20 x 20 blocks at most
    derived, _ = derive_points(s, read_priority(str(tif), s))
    assert read and all(shape[0] * shape[1] <= 400 for shape in read)
    points = [t for t in derived.targets if t.area == "a"]
    east = sum(t.value for t in points if t.xy[0] > 0)
    assert east == pytest.approx(8.0, abs=0.6)  # 4 : 1, at a coarser resolution
    # no value over the areas, infinite values, a picture with no map: one line each
    for fill, message in ((np.nan, "no finite value over the areas"),
                          (np.inf, "no finite value over the areas|infinite values")):
        with rasterio.open(tif, "w", driver="GTiff", height=1000, width=1000, count=1,
                           dtype="float32", crs="EPSG:4326",
                           transform=from_origin(lon0, lat0, step, step)) as dst:
            dst.write(np.full((1000, 1000), fill, dtype="float32"), 1)
        with pytest.raises(InputError, match=message):
            read_priority(str(tif), s)
    png = tmp_path / "map.tif"
    with rasterio.open(png, "w", driver="PNG", height=10, width=10, count=1,
                       dtype="uint8") as dst:
        dst.write(np.ones((10, 10), dtype="uint8"), 1)
    with pytest.raises(InputError, match="no coordinate reference system"):
        read_priority(str(png), s)


def test_a_scenario_of_search_areas_alone_has_no_targets_to_begin_with(tmp_path):
    """A flood area and nothing else ("targets": []) is a scenario: read,
    turned into points by the areas command, planned and checked (an empty
    target list was a numpy shape error as the message)."""
    from earlybird.cli import main
    from earlybird.io.formats import read_scenario, scenario_to_dict

    data = scenario_to_dict(generate_scenario("fig1", seed=1, targets=3))
    data["targets"] = []
    data["areas"] = [{"id": "flood", "polygon": [[0, 0], [400, 0], [400, 300], [0, 300]],
                      "value": 5.0, "footprint_m": 60.0}]
    scn, points, plan = tmp_path / "s.json", tmp_path / "p.json", tmp_path / "plan.json"
    scn.write_text(json.dumps(data))
    assert read_scenario(scn).num_targets == 0
    assert main(["areas", str(scn), "-o", str(points)]) == 0
    derived = read_scenario(points)
    assert derived.num_targets > 0 and {t.area for t in derived.targets} == {"flood"}
    assert main(["plan", str(points), "-a", "gap", "-o", str(plan)]) == 0
    assert main(["check", str(points), str(plan)]) == 0
