"""The interactive HTML report: self-contained, and it works in a real browser."""

import re
import subprocess

import pytest

from earlybird.cli import main
from earlybird.model.generate import generate_scenario
from earlybird.report import plan_report_html
from earlybird.solvers import solve
from tests.conftest import CHROMIUM


def _planned():
    s = generate_scenario("fig1", seed=5, targets=40, battery=1500.0)
    return s, solve(s, "gap").plan


def test_report_is_self_contained():
    s, plan = _planned()
    page = plan_report_html(s, plan)
    assert not re.search(r"(src|href)=\"https?://", page)  # no CDN, no tiles
    assert "<script" in page and '"flights"' in page and "t1" in page
    assert page.count("<html") == 1


def test_report_names_the_tightest_flight_and_the_wind():
    from dataclasses import replace

    from earlybird.model.metrics import tightest_flight
    from earlybird.model.plan import Plan
    from earlybird.model.wind import RoundWind, Wind, WindVector
    from earlybird.report.sentences import tightest_flight_line
    from tests.conftest import make_scenario

    # energies by hand (1 per metre, no hover): u1 flies 20 m then 60 m of its
    # 100, u2 30 m of its 50: the tightest is u1's second flight, 40 % left
    small = make_scenario([(10, 0), (30, 0), (-15, 5), (-15, -5)], [(0, 0), (-10, 0)],
                          battery=[100.0, 50.0])
    flights = Plan.from_tours(small, [[[0], [1]], [[2, 3], []]], "by hand")
    line = "u1 in round 2: 40.0 % of its battery left"
    tight = tightest_flight(small, flights)
    assert (tight.drone, tight.round, tight.battery_left) == (0, 2, pytest.approx(0.4))
    assert tightest_flight_line(small, flights) == line and line in plan_report_html(small, flights)
    s, plan = _planned()
    windy = replace(s, wind=Wind(RoundWind(WindVector(4.0, 90.0), (WindVector(6.0, 80.0),))))
    plan = solve(windy, "gap").plan
    page = plan_report_html(windy, plan)
    assert "of its battery left under its round's worst wind" in page
    assert "4 m/s from 90 deg and 1 ensemble member" in page


@pytest.mark.browser
@pytest.mark.parametrize("round_shown", [0, 1, 2])
def test_report_renders_and_the_round_selector_works_in_chromium(tmp_path, round_shown):
    s, plan = _planned()
    scn, plan_path, page = tmp_path / "s.json", tmp_path / "p.json", tmp_path / "plan.html"
    from earlybird.io.formats import write_plan, write_scenario

    write_scenario(s, scn)
    write_plan(plan, s, plan_path)
    assert main(["report", str(scn), str(plan_path), "-o", str(page)]) == 0
    url = page.as_uri() + (f"#round={round_shown}" if round_shown else "")
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", url],
        capture_output=True, text=True, timeout=120)
    dom = proc.stdout
    assert 'id="svg"' in dom, proc.stderr[-2000:]
    expected = sum(1 for _, k, _ in plan.flights() if round_shown in (0, k + 1))
    where = f" of round {round_shown}" if round_shown else " of all rounds"
    assert f"showing {expected} flight(s){where}" in dom
    assert dom.count("<polyline") == len(plan.flights())
    svg_tag = re.search(r'<svg id="svg"[^>]*>', dom).group(0)  # the map (not the profile)
    assert f'data-round="{round_shown}"' in svg_tag


@pytest.mark.browser
def test_hostile_ids_stay_text_in_chromium(tmp_path):
    """Ids that are markup (a closing script tag, a bold tag, an image with an
    onerror handler) are shown as text in the rendered page: no element comes
    from them and no script of theirs runs."""
    from dataclasses import replace

    s, _ = _planned()
    evil = '</script><img src=x onerror="document.title=\'pwned\'"><b>x</b>'
    s = replace(s, name="<b>name</b>", drones=(replace(s.drones[0], id=evil), *s.drones[1:]),
                targets=(replace(s.targets[0], id=evil + "t"), *s.targets[1:]))
    plan = solve(s, "gap").plan
    page = tmp_path / "plan.html"
    page.write_text(plan_report_html(s, plan), encoding="utf-8")
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=120)
    dom = proc.stdout
    assert 'id="svg"' in dom, proc.stderr[-2000:]
    assert "<img" not in dom and "<b>" not in dom and "pwned" not in dom.split("</title>")[0]
    assert "&lt;b&gt;x&lt;/b&gt;" in dom  # the id, as text (legend and tooltips)


@pytest.mark.browser
def test_zones_render_in_chromium_and_hostile_zone_ids_stay_text(tmp_path):
    """Restricted airspace: every zone is one SVG path, the boundary another,
    flights carry their corner points; a zone id that is markup stays text."""
    from dataclasses import replace

    from earlybird.model.airspace import Airspace
    from tests.conftest import zoned_scenario

    s = zoned_scenario(4, boundary=True)
    evil = '<img src=x onerror="document.title=\'pwned\'">'
    zones = (replace(s.airspace.no_fly[0], id=evil), s.airspace.no_fly[1])
    s = replace(s, airspace=Airspace(no_fly=zones, boundary=s.airspace.boundary))
    plan = solve(s, "ils", seed=1).plan
    page = tmp_path / "plan.html"
    from earlybird.report.html import write_plan_report

    write_plan_report(s, plan, page)
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom",
         page.as_uri()], capture_output=True, text=True, timeout=120)
    dom = proc.stdout
    assert 'id="svg"' in dom, proc.stderr[-2000:]
    assert dom.count('class="zone"') == 2 and dom.count('class="boundary"') == 1
    assert "<img" not in dom and "pwned" not in dom.split("</title>")[0]
    assert "no-fly zone &lt;img" in dom
    points = sum(len(re.search(r'points="([^"]*)"', m).group(1).split())
                 for m in re.findall(r"<polyline[^>]*>", dom))
    stops = sum(len(f) + 2 for _, _, f in plan.flights())
    assert points > stops  # corners drawn


@pytest.mark.browser
def test_over_terrain_the_report_shades_the_relief_draws_profiles_and_a_basemap(tmp_path):
    import base64
    import io
    from dataclasses import replace

    import numpy as np
    from PIL import Image

    from earlybird.io.formats import write_plan, write_scenario
    from earlybird.report.html import view_extent
    from earlybird.report.relief import basemap_png, flight_profile
    from tests.conftest import write_mbtiles
    from tests.model.test_terrain import hills

    s = replace(generate_scenario("fig1", seed=5, targets=40, battery=1500.0),
                terrain=hills(), geo_origin=(-97.445, 32.7655))
    plan = solve(s, "gap").plan
    # the profile follows the flight: it starts and ends on the depot's ground,
    # and flies agl_m above the ground in between
    u, k, flight = plan.flights()[0]
    p = flight_profile(s, u, flight)
    home = float(s.terrain.ground(s.depot_xy[u]))
    assert p["height"][0] == pytest.approx(home, abs=0.01)
    assert p["height"][-1] == pytest.approx(home, abs=0.01)
    inner = np.array(p["height"][1:-1]) - np.array(p["ground"][1:-1])
    assert np.allclose(inner, s.terrain.agl_m, atol=0.02)
    assert p["distance"][-1] == pytest.approx(
        s.legs.along([s.depot_node(u), *flight, s.depot_node(u)]).sum(), abs=0.1)
    # a basemap from an MBTiles archive, warped onto the plane: its blue lines show
    tiles = tmp_path / "t.mbtiles"  # (zoom 17: about a metre a pixel, finer than the picture's)
    write_mbtiles(tiles, -97.452, 32.76, -97.438, 32.772, zooms=(15, 17))
    png = basemap_png(s, tiles, view_extent(s), 400)
    picture = np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))
    assert picture.shape[1] == 400 and (picture[..., 3] > 0).mean() > 0.9
    blue = (picture[..., 2] > 200) & (picture[..., 0] < 40) & (picture[..., 1] < 40)
    assert blue.any(axis=1).sum() >= 2  # tile middles: horizontal lines, north up
    vector = tmp_path / "v.mbtiles"
    write_mbtiles(vector, -97.46, 32.75, -97.43, 32.78, zooms=(12,), fmt="pbf")
    from earlybird.errors import InputError

    with pytest.raises(InputError, match="vector tiles"):
        basemap_png(s, vector, view_extent(s))
    scn, plan_path, page = tmp_path / "s.json", tmp_path / "p.json", tmp_path / "plan.html"
    write_scenario(s, scn)
    write_plan(plan, s, plan_path)
    assert main(["report", str(scn), str(plan_path), "-o", str(page), "--basemap",
                 str(tiles)]) == 0
    text = page.read_text()
    assert not re.search(r"(src|href)=\"https?://", text)
    relief = re.search(r'"relief":\{"png":"data:image/png;base64,([^"]+)"', text)
    assert relief and Image.open(io.BytesIO(base64.b64decode(relief.group(1)))).size[0] > 0
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", f"--user-data-dir={tmp_path / 'profile'}",
         "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    dom = proc.stdout
    assert 'class="basemap"' in dom and 'class="relief"' in dom, proc.stderr[-2000:]
    assert 'class="ground"' in dom and 'class="drone-height"' in dom
    assert "flown 50 m above it" in dom
