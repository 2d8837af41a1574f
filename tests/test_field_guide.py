"""docs/field-guide.md, step by step, on the example it names (one mission,
start to finish: map and squad in, missions out, logs in, the replan out)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from earlybird.cli import main
from tests.conftest import REPO

pytest.importorskip("pymavlink")

EXAMPLES = REPO / "examples"


def _run(capsys, *argv) -> str:
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out


def test_the_field_guide_from_the_map_to_the_second_round(tmp_path, capsys):
    from earlybird.io.formats import plan_from_dict, read_plan_dict, read_scenario

    scn, plan = tmp_path / "scenario.json", tmp_path / "plan.json"
    # 1. the map and the squad
    out = _run(capsys, "convert", "--from", "geojson", EXAMPLES / "field-area.geojson",
               "--settings", EXAMPLES / "field-settings.toml", "-o", scn)
    s = read_scenario(scn)
    assert s.num_drones == 3 and s.areas[0].altitude_m == 60
    assert s.areas[0].footprint_m == pytest.approx(90.0)
    assert len(s.wind.nominal.ensemble) == 8 and s.airspace is not None
    # 2. the plan (as the guide gives it: the same on every machine)
    out = _run(capsys, "plan", scn, "-o", plan, "--iterations", "200000", "--restarts", "4")
    assert "site-20 (hospital-helipad)" in out  # the site inside the zone, named
    assert ": OK;" in _run(capsys, "check", scn, plan)
    # 3. what the squad takes to the field
    out = _run(capsys, "export", scn, plan, "--format", "qgc", "-o", tmp_path / "missions")
    assert "flying height 60 m" in out
    first = json.loads(sorted((tmp_path / "missions").iterdir())[0].read_text())
    items = first["mission"]["items"]
    assert items[1]["command"] == 178 and items[1]["params"][1] == 8.0  # the ground speed
    assert first["geoFence"]["polygons"]  # the helipad
    _run(capsys, "export", scn, plan, "--format", "kml", "-o", tmp_path / "maps")
    _run(capsys, "report", scn, plan, "-o", tmp_path / "plan.html")
    out = _run(capsys, "timeline", scn, plan, "-o", tmp_path / "timeline.csv")
    assert "area riverbank: 100 % of its value seen" in out
    # 4. after round 1: the sample logs the guide ships (team-2 turned back after two
    # sites), the events, the replan
    flown = plan_from_dict(read_plan_dict(plan), s)
    logs = [EXAMPLES / "field-logs" / f"team-{u}.tlog" for u in (1, 2, 3)]
    events = tmp_path / "events1.json"
    out = _run(capsys, "events", scn, plan, "--round", "1", "--from-log", *logs,
               *(a for u in (1, 2, 3) for a in ("--drone", f"team-{u}={logs[u - 1]}")),
               "--wind-from-logs", "--wind-error-mps", "2", "-o", events)
    assert "wind: the logs measured 5.8 m/s from 59 deg" in out
    doc = json.loads(events.read_text())
    inspected = {e["drone"]: e["inspected"] for e in doc["events"] if e["type"] == "flown"}
    ids = [[s.targets[i].id for i in flown.tours[u][0]] for u in range(3)]
    # the logs are of this plan (else: python examples/make_field_logs.py writes them anew)
    assert inspected == {"team-1": ids[0], "team-2": ids[1][:2], "team-3": ids[2]}
    plan2, scn2 = tmp_path / "plan2.json", tmp_path / "scenario2.json"
    _run(capsys, "replan", scn, plan, events, "-o", plan2, "--scenario-out", scn2)
    assert json.loads(plan2.read_text())["fixed_rounds"] == 1
    assert read_scenario(scn2).wind.at(1).nominal.speed_mps == pytest.approx(np.hypot(5, 3),
                                                                              abs=0.01)
    assert ": OK;" in _run(capsys, "check", scn2, plan2)
    out = _run(capsys, "export", scn2, plan2, "--format", "qgc", "-o", tmp_path / "missions2")
    assert "rounds 2 on: 1..1 are flown" in out
    assert not any("round01" in f.name for f in (tmp_path / "missions2").iterdir())
