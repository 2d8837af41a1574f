"""Mission exports and the timeline."""

import csv
import json
import xml.etree.ElementTree as ET
from dataclasses import replace

import pytest

from earlybird.cli import main
from earlybird.generate import generate_scenario
from earlybird.io.export import export_plan
from earlybird.solvers import solve
from earlybird.timeline import flight_times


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
    u, k, flight = plan.flights()[0]
    waypoints = items[1:-1]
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
    assert loader.load(str(files[0])) == len(flight) + 3  # home, takeoff, targets, return
    commands = [loader.wp(i).command for i in range(loader.count())]
    assert commands == [16, 22, *[16] * len(flight), 20]


def test_geojson_and_kml_exports(tmp_path, planned):
    s, plan = planned
    (geo,) = export_plan(s, plan, "geojson", tmp_path)
    features = json.loads(geo.read_text())["features"]
    lines = [f for f in features if f["geometry"]["type"] == "LineString"]
    points = [f for f in features if f["geometry"]["type"] == "Point"]
    assert len(lines) == len(plan.flights()) and len(points) == s.num_targets
    assert all(p["properties"]["round"] is not None for p in points)
    (kml,) = export_plan(s, plan, "kml", tmp_path)
    root = ET.parse(kml).getroot()
    assert len(root.findall(".//{http://www.opengis.net/kml/2.2}LineString")) == len(lines)


def test_export_without_geographic_reference_is_one_line(tmp_path, capsys):
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--preset", "fig1", "-o", str(scn)])
    main(["plan", str(scn), "-a", "gap", "-o", str(plan)])
    assert main(["export", str(scn), str(plan), "--format", "qgc", "-o", str(tmp_path)]) == 2
    assert "no geographic reference" in capsys.readouterr().err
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
