"""Geographic scenarios: projection accuracy, round trips, axes, and bad input."""

import json

import numpy as np
import pytest
from pyproj import Geod

from earlybird.cli import main
from earlybird.errors import InputError
from earlybird.io.geo import read_geojson, scenario_from_geojson, scenario_to_geojson, to_lonlat

LON0, LAT0 = 13.40, 52.52  # Berlin


def _collection(n_targets=30, span_deg=(0.7, 0.45), seed=0, extra=None):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.5, 0.5, size=(n_targets, 2)) * span_deg + (LON0, LAT0)
    features = [{"type": "Feature", "properties": {"role": "target", "id": f"t{i}",
                                                   "hover_s": 3.0},
                 "geometry": {"type": "Point", "coordinates": [float(x), float(y)]}}
                for i, (x, y) in enumerate(pts)]
    features.append({"type": "Feature", "properties": {"role": "depot", "id": "base",
                                                       "profile": "quad"},
                     "geometry": {"type": "Point", "coordinates": [LON0, LAT0 - 0.2]}})
    return {"type": "FeatureCollection", "features": features + (extra or [])}


SETTINGS = {"rounds": 4, "profiles": {"quad": {"battery": 30000.0, "speed_mps": 10.0}}}


def test_projected_distances_agree_with_geodesics_within_0_01_percent_over_50_km():
    # 0.7 deg of longitude x 0.45 deg of latitude at 52.5 N: about 47 km x 50 km.
    s = scenario_from_geojson(_collection(60), "area.geojson", SETTINGS)
    lonlat = to_lonlat(s, s.target_xy)
    geod = Geod(ellps="WGS84")
    i, j = np.triu_indices(len(lonlat), k=1)
    _, _, geodesic = geod.inv(lonlat[i, 0], lonlat[i, 1], lonlat[j, 0], lonlat[j, 1])
    planar = np.hypot(*(s.target_xy[i] - s.target_xy[j]).T)
    assert geodesic.max() > 45_000
    assert np.max(np.abs(planar - geodesic) / geodesic) < 1e-4


def test_axes_are_east_and_north_never_swapped():
    extra = [{"type": "Feature", "properties": {"role": "target", "id": "east"},
              "geometry": {"type": "Point", "coordinates": [LON0 + 0.1, LAT0]}},
             {"type": "Feature", "properties": {"role": "target", "id": "north"},
              "geometry": {"type": "Point", "coordinates": [LON0, LAT0 + 0.1]}}]
    s = scenario_from_geojson(_collection(0, extra=extra), "x.geojson", SETTINGS)
    east, north = s.target_xy
    assert east[0] - north[0] > 5000 and north[1] - east[1] > 5000


def test_geojson_to_scenario_and_back_keeps_coordinates_and_settings(tmp_path):
    s = scenario_from_geojson(_collection(20), "a.geojson", SETTINGS)
    path = tmp_path / "back.geojson"
    path.write_text(json.dumps(scenario_to_geojson(s)))
    again = read_geojson(path)
    np.testing.assert_allclose(again.target_xy, s.target_xy, atol=1e-6)
    assert again.rounds == 4 and again.drones[0].battery == 30000.0
    back = to_lonlat(s, s.target_xy)
    original = np.array([f["geometry"]["coordinates"] for f in _collection(20)["features"][:20]])
    np.testing.assert_allclose(back, original, atol=1e-9)


def test_convert_both_ways_and_plan_accepts_geojson_directly(tmp_path, capsys):
    geo = tmp_path / "area.geojson"
    geo.write_text(json.dumps(_collection(25)))
    settings = tmp_path / "s.toml"
    settings.write_text('rounds = 3\nweights = "ac"\n[profiles.quad]\nbattery = 30000.0\n'
                        "speed_mps = 10.0\n")
    scn = tmp_path / "s.json"
    assert main(["convert", "--from", "geojson", str(geo), "--settings", str(settings),
                 "-o", str(scn)]) == 0
    assert json.loads(scn.read_text())["geo"]["projection"] == "aeqd"
    assert main(["convert", "--from", "scenario", str(scn), "--to", "geojson", "-o",
                 str(tmp_path / "b.geojson")]) == 0
    assert main(["plan", str(geo), "--settings", str(settings), "-a", "gap", "-o",
                 str(tmp_path / "p.json")]) == 0
    assert main(["check", str(scn), str(tmp_path / "p.json")]) == 0


def _feature(role="target", coords=(LON0, LAT0), **props):
    return {"type": "Feature", "properties": {"role": role, **props},
            "geometry": {"type": "Point", "coordinates": list(coords)}}


@pytest.mark.parametrize(("data", "message"), [
    ({"type": "Feature"}, "expected a FeatureCollection"),
    (_collection(2, extra=[_feature(role="hangar", id="h1")]),
     "features[3] (h1): role must be 'target', 'depot', 'landing', 'no-fly', 'boundary' or "
     "'area', got 'hangar'"),
    (_collection(2, extra=[{"type": "Feature", "properties": {"role": "target", "id": "x"},
                            "geometry": {"type": "Point"}}]),
     "features[3] (x): coordinates must be [lon, lat], got None"),
    (_collection(2, extra=[_feature(coords=(52.5, 190.0), id="swapped")]),
     "outside [-180, 180] x [-90, 90]"),
    (_collection(2, extra=[_feature(coords=(LON0 + 3.0, LAT0), id="far")]),
     "km from the centre of the data"),
    (_collection(2, extra=[_feature(role="depot", id="d2")]), "depot needs battery"),
    (_collection(2, extra=[_feature(role="depot", id="d3", profile="jet")]),
     "unknown drone profile 'jet'"),
    (_collection(2, extra=[_feature(id="bad", hover_s=-4.0)]), "hover_s must be >= 0"),
])
def test_bad_geojson_gives_one_line_naming_the_feature(data, message):
    with pytest.raises(InputError) as info:
        scenario_from_geojson(data, "in.geojson", SETTINGS)
    assert str(info.value).startswith("in.geojson: ") and message in str(info.value)
    assert "\n" not in str(info.value)


def test_rounds_are_required(tmp_path):
    with pytest.raises(InputError, match="settings: missing 'rounds'"):
        scenario_from_geojson(_collection(3), "in.geojson", {"profiles": SETTINGS["profiles"]})


def test_invalid_json_and_bad_settings_are_one_line(tmp_path, capsys):
    geo = tmp_path / "broken.geojson"
    geo.write_text('{"type": "FeatureCollection", "features": [')
    assert main(["convert", "--from", "geojson", str(geo), "--rounds", "2", "-o",
                 str(tmp_path / "x.json")]) == 2
    assert "broken.geojson: not valid GeoJSON" in capsys.readouterr().err
    good = tmp_path / "good.geojson"
    good.write_text(json.dumps(_collection(3)))
    settings = tmp_path / "bad.toml"
    settings.write_text("rounds = = 3")
    assert main(["convert", "--from", "geojson", str(good), "--settings", str(settings), "-o",
                 str(tmp_path / "x.json")]) == 2
    assert "bad.toml: not valid TOML" in capsys.readouterr().err


def test_a_null_id_is_no_id():
    data = _collection(0, extra=[_feature(id=None), _feature(id=None, coords=(LON0 + 0.01, LAT0)),
                                 _feature(id="named", coords=(LON0, LAT0 + 0.01))])
    s = scenario_from_geojson(data, "in.geojson", SETTINGS)
    assert [t.id for t in s.targets] == ["t1", "t2", "named"]


def test_made_up_ids_never_collide_with_given_ones():
    data = _collection(0, extra=[_feature(id=None), _feature(id="t1", coords=(LON0, LAT0 + 0.01)),
                                 _feature(id=None, coords=(LON0 + 0.01, LAT0))])
    s = scenario_from_geojson(data, "in.geojson", SETTINGS)
    assert [t.id for t in s.targets] == ["t2", "t1", "t3"]


@pytest.mark.parametrize(("crs", "named"), [
    ({"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::28355"}}, "EPSG:28355"),
    ({"type": "name", "properties": {"name": "EPSG:3857"}}, "EPSG:3857"),
    ({"type": "name", "properties": {"name": "http://www.opengis.net/def/crs/EPSG/0/25832"}},
     "EPSG:25832"),
])
def test_a_foreign_crs_is_named(crs, named):
    data = dict(_collection(3), crs=crs)
    with pytest.raises(InputError, match=f"declares {named}; GeoJSON must be lon/lat WGS84"):
        scenario_from_geojson(data, "in.geojson", SETTINGS)


@pytest.mark.parametrize("name", ["urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:OGC::CRS84",
                                  "EPSG:4326", "urn:ogc:def:crs:EPSG::4326",
                                  "http://www.opengis.net/def/crs/OGC/1.3/CRS84"])
def test_crs84_is_accepted_in_every_spelling(name):
    data = dict(_collection(3), crs={"type": "name", "properties": {"name": name}})
    assert scenario_from_geojson(data, "in.geojson", SETTINGS).num_targets == 3


def test_an_unknown_crs_is_refused_naming_it():
    data = dict(_collection(3), crs={"type": "name", "properties": {"name": "my-own-grid"}})
    with pytest.raises(InputError, match="declares my-own-grid, not a coordinate system"):
        scenario_from_geojson(data, "in.geojson", SETTINGS)


def test_convert_to_geojson_takes_an_origin(tmp_path, capsys):
    scn, out = tmp_path / "s.json", tmp_path / "s.geojson"
    main(["generate", "--preset", "fig1", "--targets", "5", "-o", str(scn)])
    assert main(["convert", str(scn), "--from", "scenario", "--to", "geojson", "--origin",
                 "13.4,52.5", "-o", str(out)]) == 0
    back = read_geojson(out)
    assert back.num_targets == 5 and abs(back.geo_origin[1] - 52.5) < 0.05


def test_wind_settings_and_airspeed_profiles_travel_through_geojson(tmp_path):
    settings = {"rounds": 3, "wind": {"speed_mps": 6.0, "from_deg": 250.0,
                                      "ensemble": [{"speed_mps": 9.0, "from_deg": 230.0}]},
                "profiles": {"quad": {"battery": 30000.0, "speed_mps": 10.0,
                                      "max_airspeed_mps": 18.0}}}
    s = scenario_from_geojson(_collection(10), "a.geojson", settings)
    assert s.windy and s.wind.nominal.ensemble[0].speed_mps == 9.0
    assert s.drones[0].max_airspeed_mps == 18.0
    again = scenario_from_geojson(scenario_to_geojson(s), "b.geojson")
    assert again.wind == s.wind and again.drones[0].max_airspeed_mps == 18.0
    bad = dict(settings, wind={"speed_mps": 6.0, "from_deg": 400.0})
    with pytest.raises(InputError, match=r"a.geojson: settings.wind.from_deg: must be in"):
        scenario_from_geojson(_collection(10), "a.geojson", bad)
    # the forecast's error: eight more members, after the given one
    spread = dict(settings, wind=dict(settings["wind"], error_mps=2.0))
    members = scenario_from_geojson(_collection(10), "a.geojson", spread).wind.nominal.ensemble
    assert len(members) == 9 and members[0].speed_mps == 9.0
    for error in (-1, "2", True):
        bad = dict(settings, wind=dict(settings["wind"], error_mps=error))
        with pytest.raises(InputError, match=r"a.geojson: settings.wind.error_mps: must be a "
                                             r"number >= 0"):
            scenario_from_geojson(_collection(10), "a.geojson", bad)


def test_search_areas_in_geojson_become_points_with_the_camera_footprint(tmp_path):
    pytest.importorskip("shapely")
    area = {"type": "Feature", "properties": {"role": "area", "id": "park", "value": 10.0},
            "geometry": {"type": "Polygon", "coordinates": [[
                [LON0 - 0.004, LAT0 - 0.002], [LON0 + 0.004, LAT0 - 0.002],
                [LON0 + 0.004, LAT0 + 0.003], [LON0 - 0.004, LAT0 + 0.003],
                [LON0 - 0.004, LAT0 - 0.002]]]}}
    geo = tmp_path / "a.geojson"
    geo.write_text(json.dumps(_collection(3, span_deg=(0.01, 0.01), extra=[area])))
    settings = tmp_path / "s.toml"
    settings.write_text('rounds = 3\naltitude_m = 60\nsensor_width_mm = 13.2\n'
                        'focal_length_mm = 8.8\n[profiles.quad]\nbattery = 300000.0\n'
                        'speed_mps = 10.0\n')
    out = tmp_path / "s.json"
    assert main(["convert", "--from", "geojson", str(geo), "--settings", str(settings),
                 "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["areas"][0]["footprint_m"] == pytest.approx(60 * 13.2 / 8.8)
    points = [t for t in data["targets"] if t.get("area") == "park"]
    assert points and sum(t["value"] for t in points) == pytest.approx(10.0)
    assert all(t["radius_m"] == pytest.approx(45.0) for t in points)
    # back to GeoJSON and in again: the points are kept, not derived twice
    back = tmp_path / "b.geojson"
    assert main(["convert", "--from", "scenario", str(out), "--to", "geojson", "-o",
                 str(back)]) == 0
    again = tmp_path / "again.json"
    assert main(["convert", "--from", "geojson", str(back), "-o", str(again)]) == 0
    assert len(json.loads(again.read_text())["targets"]) == len(data["targets"])
    # the footprint holds at 60 m: the area says so, through both formats, and its
    # points are flown there whatever the missions' own height
    assert data["areas"][0]["altitude_m"] == 60
    assert json.loads(again.read_text())["areas"][0]["altitude_m"] == 60
    missions = tmp_path / "missions"
    assert main(["plan", str(out), "-a", "gap", "-o", str(tmp_path / "p.json")]) == 0
    assert main(["export", str(out), str(tmp_path / "p.json"), "--format", "qgc",
                 "--altitude", "40", "-o", str(missions)]) == 0
    ids = {t["id"] for t in points}
    plan = json.loads((tmp_path / "p.json").read_text())
    for path in sorted(missions.iterdir()):
        drone = json.loads(path.read_text())
        waypoints = [i for i in drone["mission"]["items"] if i["command"] == 16]
        assert {w["params"][6] for w in waypoints} <= {40.0, 60.0}
        assert drone["mission"]["items"][0]["params"][6] == 40.0  # take-off: --altitude
    seen = [w["params"][6] for path in missions.iterdir()
            for w in json.loads(path.read_text())["mission"]["items"] if w["command"] == 16]
    flown = [t for tour in plan["tours"] for r in tour["rounds"] for t in r]
    assert seen.count(60.0) == sum(t in ids for t in flown) > 0
    # a detail requirement: 90 m over 5472 px is 1.64 cm a pixel
    camera = {"rounds": 3, "altitude_m": 60, "sensor_width_mm": 13.2, "focal_length_mm": 8.8,
              "image_width_px": 5472, "profiles": {"quad": {"battery": 30000.0,
                                                            "speed_mps": 10.0}}}
    assert read_geojson(geo, dict(camera, max_gsd_cm=2.0)).areas[0].altitude_m == 60
    with pytest.raises(InputError, match=r"at altitude_m 60 the camera sees 1.64 cm a pixel, "
                                         r"coarser than max_gsd_cm 1: fly at 36.4 m or lower"):
        read_geojson(geo, dict(camera, max_gsd_cm=1.0))
    no_width = {k: v for k, v in camera.items() if k != "image_width_px"}
    with pytest.raises(InputError, match="max_gsd_cm needs image_width_px"):
        read_geojson(geo, dict(no_width, max_gsd_cm=1.0))
    # no footprint anywhere: one line
    with pytest.raises(InputError, match=r"\(park\): footprint_m: give it on the area"):
        read_geojson(geo, {"rounds": 3, "profiles": {"quad": {"battery": 30000.0,
                                                              "speed_mps": 10.0}}})


@pytest.mark.parametrize(("toml", "message"), [
    ("rounds = 4\nmax_gsd = 1.0\n", "settings.max_gsd: unknown key (did you mean 'max_gsd_cm'?)"),
    ("rounds = 4\nrouns = 5\n", "settings.rouns: unknown key (did you mean 'rounds'?)"),
    ("rounds = 4\n[profiles.quad]\nbattery = 1\nspeed_mps = 8\nmax_airspeed = 3\n",
     "settings.profiles.quad.max_airspeed: unknown key (did you mean 'max_airspeed_mps'?)"),
    ("rounds = 4\n[camera]\naltitude_m = 50\n", "settings.camera: unknown key (known: "),
    ("rounds = 4\n[wind]\nspeed_mps = 3\nfrom_deg = 10\nerror = 2\n",
     "settings.wind.error: unknown key (did you mean 'error_mps'?)"),
])
def test_a_misspelt_or_unknown_setting_is_refused_naming_the_settings_file(tmp_path, capsys,
                                                                         toml, message):
    good = tmp_path / "map.geojson"
    good.write_text(json.dumps(_collection(3)))
    (tmp_path / "squad.toml").write_text(toml)
    assert main(["convert", "--from", "geojson", str(good), "--settings",
                 str(tmp_path / "squad.toml"), "-o", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert f"squad.toml: {message}" in err and err.count("\n") == 1


def test_a_bad_setting_value_names_the_settings_file_and_a_bom_is_read(tmp_path, capsys):
    good = tmp_path / "map.geojson"
    good.write_text(json.dumps(_collection(3)))
    settings = tmp_path / "squad.toml"
    settings.write_bytes(b"\xef\xbb\xbfrounds = 4\nclearance_m = -3\n"
                         b"[profiles.quad]\nbattery = 30000.0\nspeed_mps = 10.0\n")
    assert main(["convert", "--from", "geojson", str(good), "--settings", str(settings),
                 "-o", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert "squad.toml: settings: clearance_m" in err and "map.geojson" not in err
    settings.write_bytes(b"\xef\xbb\xbfrounds = 4\n"
                         b"[profiles.quad]\nbattery = 30000.0\nspeed_mps = 10.0\n")
    assert main(["convert", "--from", "geojson", str(good), "--settings", str(settings),
                 "-o", str(tmp_path / "x.json")]) == 0


def test_a_feature_id_names_the_point():
    data = _collection(0, extra=[{**_feature(), "id": "site-7"},
                                 {**_feature(coords=(LON0, LAT0 + 0.01), id="own"), "id": "x"}])
    s = scenario_from_geojson(data, "in.geojson", SETTINGS)
    assert [t.id for t in s.targets] == ["site-7", "own"]  # properties.id wins


def test_an_area_footprint_in_metres_is_flown_where_the_camera_sees_it(tmp_path, capsys):
    pytest.importorskip("shapely")
    area = {"type": "Feature", "properties": {"role": "area", "id": "bank",
                                              "footprint_m": 60.0},
            "geometry": {"type": "Polygon", "coordinates": [[
                [LON0 - 0.002, LAT0 - 0.001], [LON0 + 0.002, LAT0 - 0.001],
                [LON0 + 0.002, LAT0 + 0.001], [LON0 - 0.002, LAT0 + 0.001],
                [LON0 - 0.002, LAT0 - 0.001]]]}}
    data = _collection(3, span_deg=(0.01, 0.01), extra=[area])
    camera = {**SETTINGS, "sensor_width_mm": 13.2, "focal_length_mm": 8.8}
    # 60 m across with 13.2 mm over 8.8 mm: 40 m up (the settings' camera)
    assert scenario_from_geojson(data, "a.geojson", camera).areas[0].altitude_m == 40.0
    # with no camera the height is unknown, and export says what it flies
    geo = tmp_path / "a.geojson"
    geo.write_text(json.dumps(data))
    settings = tmp_path / "s.json"
    settings.write_text(json.dumps(SETTINGS))
    out = tmp_path / "s1.json"
    assert main(["convert", "--from", "geojson", str(geo), "--settings", str(settings),
                 "-o", str(out)]) == 0
    assert main(["plan", str(out), "-a", "gap", "-o", str(tmp_path / "p.json")]) == 0
    capsys.readouterr()
    assert main(["export", str(out), str(tmp_path / "p.json"), "--format", "qgc",
                 "-o", str(tmp_path / "m")]) == 0
    assert "area bank: no flying height for its 60 m footprint" in capsys.readouterr().err
