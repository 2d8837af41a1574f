"""Mission exports and the timeline."""

import csv
import json
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import replace

import pytest

from earlybird.cli import main
from earlybird.io.export import export_plan
from earlybird.model.generate import generate_scenario
from earlybird.model.timeline import flight_times
from earlybird.solvers import solve
from tests.conftest import mavsdk_import


@pytest.fixture
def planned():
    s = replace(generate_scenario("fig1", seed=2, targets=25, recharge_s=600.0),
                geo_origin=(-3.70, 40.42))
    return s, solve(s, "gap").plan


def test_qgc_plans_one_per_drone_and_round(tmp_path, planned):
    s, plan = planned
    files = export_plan(s, plan, "qgc", tmp_path, altitude_m=40.0, firmware="ardupilot")
    assert len(files) == len(plan.flights())
    data = json.loads(files[0].read_text())
    assert (data["fileType"], data["version"], data["mission"]["version"]) == ("Plan", 1, 2)
    assert data["geoFence"] == {"version": 2, "circles": [], "polygons": []}
    assert data["rallyPoints"] == {"version": 2, "points": []}
    assert data["mission"]["firmwareType"] == 3 and data["mission"]["vehicleType"] == 2
    items = data["mission"]["items"]
    assert items[0]["command"] == 22 and items[-1]["command"] == 20
    # the ground speed the plan's times assume (type 1: ground speed; throttle as is)
    u, k, flight = plan.flights()[0]
    assert items[1]["command"] == 178
    assert items[1]["params"][:3] == [1.0, s.drones[u].speed_mps, -1.0]
    waypoints = items[2:-1]
    assert [w["command"] for w in waypoints] == [16] * len(flight)
    assert all(w["params"][0] == s.targets[t].hover_s for w, t in zip(waypoints, flight,
                                                                      strict=True))
    assert all(w["params"][6] == 40.0 for w in waypoints)
    home = data["mission"]["plannedHomePosition"]
    assert abs(home[0] - 40.42) < 0.01 and abs(home[1] + 3.70) < 0.01  # lat, lon


def test_wpl_reads_back_with_pymavlink(tmp_path, planned):
    from pymavlink import mavwp

    s, plan = planned
    files = export_plan(s, plan, "wpl", tmp_path)
    u, k, flight = plan.flights()[0]
    loader = mavwp.MAVWPLoader()
    # home, takeoff, speed, targets, return
    assert loader.load(str(files[0])) == len(flight) + 4
    commands = [loader.wp(i).command for i in range(loader.count())]
    assert commands == [16, 22, 178, *[16] * len(flight), 20]
    speed = loader.wp(2)
    assert (speed.param1, speed.param2, speed.param3) == (1.0, s.drones[u].speed_mps, -1.0)


def test_geojson_and_kml_exports(tmp_path, planned):
    s, plan = planned
    (geo,) = export_plan(s, plan, "geojson", tmp_path)
    features = json.loads(geo.read_text())["features"]
    lines = [f for f in features if f["geometry"]["type"] == "LineString"]
    points = [f for f in features if f["properties"].get("role") == "target"]
    assert len(lines) == len(plan.flights()) and len(points) == s.num_targets
    assert all(p["properties"]["round"] is not None for p in points)
    depots = [f for f in features if f["properties"].get("role") == "depot"]
    assert [f["properties"]["id"] for f in depots] == [d.id for d in s.drones]
    (kml,) = export_plan(s, plan, "kml", tmp_path)
    root = ET.parse(kml).getroot()
    assert len(root.findall(".//{http://www.opengis.net/kml/2.2}LineString")) == len(lines)


def test_export_without_geographic_reference_is_one_line(tmp_path, capsys):
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--preset", "fig1", "-o", str(scn)])
    main(["plan", str(scn), "-a", "gap", "-o", str(plan)])
    assert main(["export", str(scn), str(plan), "--format", "qgc", "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no geographic reference" in err and str(scn) in err  # names the file
    assert main(["export", str(scn), str(plan), "--format", "kml", "-o", str(tmp_path),
                 "--origin", "2.35,48.85"]) == 0
    assert main(["export", str(scn), str(plan), "--format", "kml", "-o", str(tmp_path),
                 "--origin", "48.85"]) == 2


def test_timeline_follows_the_recharge_rule(tmp_path, planned, capsys):
    s, plan = planned
    flights = flight_times(s, plan)
    for u in range(s.num_drones):
        own = [f for f in flights if f.drone == u]
        for before, after in zip(own, own[1:], strict=False):
            assert after.takeoff_s == pytest.approx(before.landing_s + s.recharge_s)
    scn, plan_path = tmp_path / "s.json", tmp_path / "p.json"
    from earlybird.io.formats import write_plan, write_scenario

    write_scenario(s, scn)
    write_plan(plan, s, plan_path)
    csv_path, png = tmp_path / "t.csv", tmp_path / "g.png"
    assert main(["timeline", str(scn), str(plan_path), "-o", str(csv_path), "--gantt",
                 str(png)]) == 0
    rows = list(csv.DictReader(csv_path.open()))
    assert sum(r["event"] == "inspect" for r in rows) == plan.metrics.total_coverage
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert "takeoff" in capsys.readouterr().out


def _hostile(tmp_path):
    """A planned scenario whose ids try to escape, break paths and inject markup."""
    s = replace(generate_scenario("fig1", seed=2, targets=40, drones=3, battery=900.0,
                                  rounds=2), geo_origin=(-3.70, 40.42))
    ids = ["../../evil", "/tmp/eb-abs-evil", "Hangar 2/North"]
    drones = tuple(replace(d, id=i) for d, i in zip(s.drones, ids, strict=True))
    targets = (replace(s.targets[0], id="</script><b>x</b>&\x01"), *s.targets[1:])
    s = replace(s, drones=drones, targets=targets, name="<kml>$x$ & __DATA__")
    plan = solve(s, "gap").plan
    assert {u for u, _, _ in plan.flights()} == {0, 1, 2}  # every id is used
    return s, plan


@pytest.mark.parametrize("fmt", ["qgc", "wpl", "geojson", "kml"])
def test_hostile_ids_never_write_outside_the_output_folder(tmp_path, fmt):
    s, plan = _hostile(tmp_path)
    out = tmp_path / "deep" / "out"
    files = export_plan(s, plan, fmt, out)
    assert files and all(f.parent == out for f in files)
    assert sorted(p.name for p in out.iterdir()) == sorted(f.name for f in files)
    assert not list(tmp_path.glob("evil*")) and not os.path.exists("/tmp/eb-abs-evil-round01.plan")
    if fmt in ("qgc", "wpl"):
        assert len(files) == len(plan.flights())
        assert any(f.name.startswith("Hangar_2_North-") for f in files)


def test_kml_of_hostile_ids_is_well_formed_and_keeps_the_ids(tmp_path):
    s, plan = _hostile(tmp_path)
    (kml,) = export_plan(s, plan, "kml", tmp_path)
    root = ET.parse(kml).getroot()  # would raise on broken markup or a control character
    ns = "{http://www.opengis.net/kml/2.2}"
    names = [e.text for e in root.iter(f"{ns}name")]
    assert "Hangar 2/North round 1" in names and "../../evil round 1" in names
    assert "</script><b>x</b>&\ufffd" in names


def test_report_of_hostile_ids_keeps_them_as_text(tmp_path):
    from earlybird.report import plan_report_html

    s, plan = _hostile(tmp_path)
    page = plan_report_html(s, plan)
    body = page[page.index('<script id="data"'):]
    script = body[: body.index("</script>") + len("</script>")]
    assert "<b>" not in script and "</script><b>" not in page
    payload = json.loads(script[script.index(">") + 1: -len("</script>")])
    assert payload["targets"][0]["id"] == "</script><b>x</b>&\x01"
    assert "__DATA__" in page.split("<title>")[1].split("</title>")[0]


def test_plots_of_ids_with_dollar_signs_are_drawn(tmp_path):
    from earlybird.plotting import save_gantt, save_plan_figure

    s, plan = _hostile(tmp_path)
    s = replace(s, drones=(replace(s.drones[0], id="$\\frac{"), *s.drones[1:]))
    save_plan_figure(s, plan, tmp_path / "p.png")
    save_gantt(s, plan, tmp_path / "g.png")
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"


def test_timeline_csv_cells_are_never_formulas(tmp_path):
    from earlybird.io.timeline import write_timeline_csv

    s = replace(generate_scenario("fig1", seed=2, targets=6), geo_origin=(0.0, 0.0))
    s = replace(s, targets=(replace(s.targets[0], id="=HYPERLINK(\"x\")"), *s.targets[1:]))
    plan = solve(s, "gap").plan
    write_timeline_csv(s, plan, tmp_path / "t.csv")
    cells = [r["target"] for r in csv.DictReader((tmp_path / "t.csv").open())]
    assert "'=HYPERLINK(\"x\")" in cells and not any(c.startswith("=") for c in cells)


def test_yaw_is_nan_unless_a_heading_is_given(tmp_path, planned):
    """param4 0 means "face north" in MAVLink; NaN keeps the yaw mode."""
    from pymavlink import mavwp

    s, plan = planned
    qgc = export_plan(s, plan, "qgc", tmp_path / "a")[0]
    items = json.loads(qgc.read_text())["mission"]["items"]
    assert all(i["params"][3] is None for i in items if i["command"] in (16, 22))
    wpl = export_plan(s, plan, "wpl", tmp_path / "b")[0]
    loader = mavwp.MAVWPLoader()
    loader.load(str(wpl))
    assert all(math.isnan(loader.wp(i).param4) for i in range(1, loader.count() - 1)
               if loader.wp(i).command in (16, 22))
    qgc = export_plan(s, plan, "qgc", tmp_path / "c", heading_deg=90.0)[0]
    items = json.loads(qgc.read_text())["mission"]["items"]
    assert all(i["params"][3] == 90.0 for i in items if i["command"] in (16, 22))
    with pytest.raises(ValueError, match="--heading"):
        export_plan(s, plan, "qgc", tmp_path / "d", heading_deg=400.0)


def test_kml_colours_match_the_report_and_every_target_is_there(tmp_path):
    from earlybird.colours import DRONE_COLOURS

    s = replace(generate_scenario("fig1", seed=2, targets=40, battery=300.0, rounds=1),
                geo_origin=(0.0, 0.0))
    plan = solve(s, "gap").plan
    assert plan.metrics.total_coverage < s.num_targets  # some never inspected
    (kml,) = export_plan(s, plan, "kml", tmp_path)
    root = ET.parse(kml).getroot()
    ns = "{http://www.opengis.net/kml/2.2}"
    style = root.find(f".//{ns}Style[@id='d0']/{ns}LineStyle/{ns}color").text
    assert DRONE_COLOURS[0] == "#1f77b4" and style == "ffb4771f"  # aabbggrr
    points = root.findall(f".//{ns}Point")
    assert len(points) == s.num_targets
    uninspected = [p for p in root.iter(f"{ns}Placemark")
                   if p.find(f"{ns}styleUrl").text == "#uninspected"]
    assert len(uninspected) == s.num_targets - plan.metrics.total_coverage


def test_qgc_plans_import_in_mavsdk(tmp_path):
    """MAVSDK 4.1 (a real ground-station library) imports every .plan, hostile
    ids included, with the flight's commands and NaN yaw."""
    pytest.importorskip("mavsdk")

    s, plan = _hostile(tmp_path)
    out = tmp_path / "missions"
    files = export_plan(s, plan, "qgc", out)
    imported = mavsdk_import(out)
    assert sorted(r["file"] for r in imported) == sorted(f.name for f in files)
    for row in imported:
        commands = row["commands"]
        assert commands[:2] == [22, 178] and commands[-1] == 20
        assert set(commands[2:-1]) == {16}
        assert all(p is None for c, p in zip(commands, row["param4"], strict=True)
                   if c in (16, 22))
    # every target of every flight is one waypoint (TAKEOFF, the speed and RTL around them)
    assert sum(len(r["commands"]) - 3 for r in imported) == sum(len(f) for _, _, f in
                                                                   plan.flights())


def kml_placemarks(node):
    """Every placemark of a fastkml document, through its folders."""
    for feature in getattr(node, "features", None) or ():
        if getattr(feature, "geometry", None) is not None:
            yield feature
        yield from kml_placemarks(feature)


def test_kml_reads_back_with_fastkml_and_geojson_with_shapely(tmp_path):
    """Real readers: fastkml parses the KML (one line per flight, a point per
    target); shapely finds every GeoJSON geometry valid, flights closed at
    their depot, every target a point."""
    pytest.importorskip("fastkml")
    shapely_geometry = pytest.importorskip("shapely.geometry")
    from fastkml import kml as fkml

    s, plan = _hostile(tmp_path)
    (kml_path,) = export_plan(s, plan, "kml", tmp_path / "k")
    (doc,) = fkml.KML.from_string(kml_path.read_bytes()).features
    placemarks = list(doc.features)
    kinds = [type(p.geometry).__name__ for p in placemarks]
    assert kinds.count("LineString") == len(plan.flights())
    assert kinds.count("Point") == s.num_targets
    assert {p.name for p in placemarks} >= {"Hangar 2/North round 1", "../../evil round 1"}
    (geo_path,) = export_plan(s, plan, "geojson", tmp_path / "g")
    features = json.loads(geo_path.read_text())["features"]
    shapes = [shapely_geometry.shape(f["geometry"]) for f in features]
    assert all(g.is_valid for g in shapes)
    lines = [g for g in shapes if g.geom_type == "LineString"]
    assert len(lines) == len(plan.flights())
    assert all(line.coords[0] == line.coords[-1] for line in lines)  # back at the depot
    assert sum(g.geom_type == "Point" for g in shapes) == s.num_targets + s.num_drones


def test_export_never_overwrites_an_input(tmp_path, capsys):
    """An input named like an output (plan.geojson, u1-round01.waypoints) in
    the output folder: refused before anything is written."""
    scn = tmp_path / "s.json"
    main(["generate", "--preset", "fig1", "--targets", "12", "-o", str(scn)])
    for name, fmt in (("plan.geojson", "geojson"), ("plan.kml", "kml"),
                      ("u1-round01.waypoints", "wpl"), ("u1-round01.plan", "qgc")):
        plan = tmp_path / name
        assert main(["plan", str(scn), "-a", "gap", "-o", str(plan)]) == 0
        before = plan.read_bytes()
        capsys.readouterr()
        code = main(["export", str(scn), str(plan), "--format", fmt, "--origin", "8.5,47.4",
                     "-o", str(tmp_path)])
        err = capsys.readouterr().err
        assert code == 2 and "is also an input file" in err and name in err, (name, err)
        assert plan.read_bytes() == before
        written = [p.name for p in tmp_path.iterdir() if p.suffix in (".plan", ".waypoints",
                                                                      ".kml", ".geojson")]
        assert written == [name], written  # nothing else was written either
        plan.unlink()


def test_drone_colours_do_not_repeat_within_thirty_drones():
    from earlybird.colours import DRONE_COLOURS, UNINSPECTED

    assert len(DRONE_COLOURS) == 30
    assert len({c.lower() for c in DRONE_COLOURS} | {UNINSPECTED}) == 31


def test_area_points_take_a_picture_in_qgc_and_wpl_missions(tmp_path):
    pytest.importorskip("shapely")
    from pymavlink import mavwp

    from earlybird.io.formats import scenario_from_dict, scenario_to_dict
    from earlybird.operations.areas import derive_points

    data = scenario_to_dict(replace(generate_scenario("fig1", seed=2, targets=3),
                                    geo_origin=(-3.70, 40.42)))
    data["areas"] = [{"id": "a", "polygon": [[100, 100], [300, 100], [300, 200], [100, 200]],
                      "value": 1.0, "footprint_m": 60.0}]
    s, _ = derive_points(scenario_from_dict(data))
    plan = solve(s, "gap").plan
    out = tmp_path / "qgc"
    export_plan(s, plan, "qgc", out)
    area_points = {i for i, t in enumerate(s.targets) if t.area == "a"}
    shots = sum(1 for _, _, f in plan.flights() for i in f if i in area_points)
    imported = mavsdk_import(out)  # MAVSDK takes the capture items
    commands = [c for row in imported for c in row["commands"]]
    assert commands.count(2000) == shots > 0
    for row in imported:  # each capture right after a waypoint
        c = row["commands"]
        assert all(c[k - 1] == 16 for k in range(len(c)) if c[k] == 2000)
    wpl = tmp_path / "wpl"
    files = export_plan(s, plan, "wpl", wpl)
    loader = mavwp.MAVWPLoader()
    count = 0
    for f in files:
        loader.load(str(f))
        count += sum(1 for k in range(loader.count()) if loader.wp(k).command == 2000)
    assert count == shots


def test_geojson_and_kml_draw_the_areas_with_when_they_are_seen(tmp_path):
    pytest.importorskip("shapely")
    import fastkml
    import shapely.geometry

    from earlybird.io.export import plan_geojson, plan_kml
    from earlybird.io.formats import scenario_from_dict, scenario_to_dict
    from earlybird.operations.areas import derive_points

    data = scenario_to_dict(replace(generate_scenario("fig1", seed=2, targets=3),
                                    geo_origin=(-3.70, 40.42)))
    data["areas"] = [{"id": "a<&>", "polygon": [[100, 100], [300, 100], [300, 200],
                                                [100, 200]], "value": 2.0, "footprint_m": 60.0}]
    s, _ = derive_points(scenario_from_dict(data))
    plan = solve(s, "gap").plan
    geo = plan_geojson(s, plan)
    areas = [f for f in geo["features"] if f["properties"].get("role") == "area"]
    assert len(areas) == 1 and shapely.geometry.shape(areas[0]["geometry"]).is_valid
    share = areas[0]["properties"]["seen_by_round"]
    assert share == sorted(share) and share[-1] == 1.0  # gap covers this small area
    assert areas[0]["properties"]["fully_seen_round"] == share.index(1.0) + 1
    doc = fastkml.kml.KML.from_string(plan_kml(s, plan).encode())
    shapes = {p.name: type(p.geometry).__name__ for p in kml_placemarks(doc)}
    assert shapes.get("area a<&>") == "Polygon", shapes  # the reader unescapes the id


def test_the_missions_zip_holds_every_flight_s_missions_the_maps_and_both_files(tmp_path):
    """io.export.missions_zip (the web planner's download): one QGC and one WPL
    mission per flight still to fly, under safe names, the maps, and the plan
    and scenario files that read back as the same plan."""
    import io
    import zipfile

    from earlybird.check import check_plan
    from earlybird.io.export import mission_file_stems, missions_zip
    from earlybird.io.formats import plan_to_dict, scenario_from_dict

    s, plan = _hostile(tmp_path)
    names = zipfile.ZipFile(io.BytesIO(missions_zip(s, plan))).namelist()
    stems = mission_file_stems(s, plan)
    assert sorted(n for n in names if n.startswith("qgc/")) == sorted(
        f"qgc/{stem}.plan" for stem in stems.values())
    assert sorted(n for n in names if n.startswith("wpl/")) == sorted(
        f"wpl/{stem}.waypoints" for stem in stems.values())
    assert {"plan.json", "scenario.json"} <= set(names)
    assert any(n.endswith(".kml") for n in names) and any(n.endswith(".geojson") for n in names)
    assert all(".." not in n and not n.startswith("/") for n in names)
    archive = zipfile.ZipFile(io.BytesIO(missions_zip(s, plan)))
    scenario = scenario_from_dict(json.loads(archive.read("scenario.json")))
    data = json.loads(archive.read("plan.json"))
    assert data["tours"] == plan_to_dict(plan, s)["tours"] and check_plan(scenario, data).ok
