"""The web planner in a real browser: Playwright driving Debian's headless
Chromium against ``earlybird serve`` in its own process. Open the page, load
``examples/``, plan, switch rounds, draw a no-fly zone and replan, download
the mission zip and read its ``.plan`` files; hostile ids stay text."""

from __future__ import annotations

import io
import json
import time
import urllib.request
import zipfile

import numpy as np
import pytest

from tests.conftest import CHROMIUM, REPO, serve_process

try:
    import playwright.sync_api as pw
except ImportError:  # make test installs it; without it the tests fail there, skip elsewhere
    pw = None

pytestmark = pytest.mark.browser("playwright")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_process(tmp_path_factory.mktemp("serve-data"))


@pytest.fixture(scope="module")
def browser():
    with pw.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def _open(browser, server: str, path, summary: str, *, height: int = 768,
          downloads: bool = False):
    """A new page on the planner with the scenario at ``path`` loaded (its
    summary says ``summary``: a Plan before that would be ignored)."""
    page = browser.new_page(viewport={"width": 1366, "height": height},
                            accept_downloads=downloads)
    page.goto(server)
    pw.expect(page.locator("#server")).to_contain_text("v")
    page.set_input_files("#file", str(path))
    pw.expect(page.locator("#scn-summary")).to_contain_text(summary)
    return page


def _api(url: str, path: str) -> dict:
    with urllib.request.urlopen(f"{url}{path}", timeout=10) as r:
        return json.load(r)


def _paths_without_fill(page) -> int:
    return page.evaluate("document.querySelectorAll('.leaflet-overlay-pane path[fill=\"none\"]')"
                         ".length")


@pytest.mark.slow
def test_load_plan_rounds_zone_replan_and_missions(server, browser, tmp_path):
    page = browser.new_page(viewport={"width": 1366, "height": 768}, accept_downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(server)
    pw.expect(page.locator("#server")).to_contain_text("v")
    page.fill("#origin", "8.54, 47.37")
    page.set_input_files("#file", str(REPO / "examples" / "paper-650.json"))
    pw.expect(page.locator("#scn-summary")).to_contain_text("650 targets")
    # every control has a label (keyboard and screen-reader reachable)
    unlabelled = page.evaluate("""[...document.querySelectorAll('input, select')]
        .filter(e => e.type !== 'file' && !e.labels?.length && !e.getAttribute('aria-label'))
        .map(e => e.id)""")
    assert unlabelled == []
    # keyboard: Tab from the top reaches the file picker and the Plan button
    reached = set()
    page.click("h1")  # the sequential focus starting point: the top of the page
    for _ in range(60):
        page.keyboard.press("Tab")
        reached.add(page.evaluate("document.activeElement.id"))
    assert {"file", "origin", "method", "plan"} <= reached
    assert "finish-shape" not in reached  # hidden until a shape is being drawn
    pressed = time.perf_counter()
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    shown_s = time.perf_counter() - pressed
    pw.expect(page.locator("#progress")).to_contain_text("done")
    print(f"paper-650: Plan pressed to plan drawn in {shown_s:.2f} s")
    pw.expect(page.locator("#metrics")).to_contain_text("650 of 650")
    job = _api(server, f"/api/jobs/{page.evaluate('state.job.id')}/flights")
    last = max(f["round"] for f in job["flights"])  # options up to it, never all N
    assert page.locator("#round option").count() == 1 + last  # all, 1..last
    all_rounds = _paths_without_fill(page)
    page.select_option("#round", "1")
    first_round = _paths_without_fill(page)
    assert 0 < first_round < all_rounds  # one round's flights only
    assert page.locator("#timeline rect").count() > 0
    # draw a no-fly zone on the map (four clicks, then finish) and replan after round 1
    page.click("[data-tool=no_fly]")
    box = page.locator("#map").bounding_box()
    cx, cy = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.45
    for dx, dy in ((-40, -40), (40, -40), (40, 40), (-40, 40)):
        page.mouse.click(cx + dx, cy + dy)
    page.click("#finish-shape")
    pw.expect(page.locator("#zones")).to_contain_text("no-fly zone1")
    # move one corner of it by dragging its handle
    page.click("[data-tool=edit]")
    before = page.evaluate("state.scenario.no_fly[0].polygon[0].slice()")
    handle = page.locator(".corner-handle").first.bounding_box()
    page.mouse.move(handle["x"] + 6, handle["y"] + 6)
    page.mouse.down()
    page.mouse.move(handle["x"] + 26, handle["y"] + 16, steps=5)
    page.mouse.up()
    after = page.evaluate("state.scenario.no_fly[0].polygon[0]")
    assert after[0] > before[0] and after[1] < before[1]  # right and down (y grows up)
    page.click("[data-tool=pan]")
    page.select_option("#after", "1")
    first_job = page.evaluate("state.job.id")
    page.click("#replan")
    page.wait_for_function("(old) => state.job && state.job.id !== old", arg=first_job,
                           timeout=60_000)
    pw.expect(page.locator("#progress")).to_contain_text("done")
    job = _api(server, f"/api/jobs/{page.evaluate('state.job.id')}")
    assert job["kind"] == "replan" and job["plan"]["fixed_rounds"] == 1
    assert job["summary"]["check"] == "OK"
    scenario = _api(server, f"/api/scenarios/{job['result_scenario_id']}")
    assert [z["id"] for z in scenario["no_fly"]] == ["zone1"]
    assert "(flown)" in page.locator("#round option").nth(1).text_content()
    # the missions of the rounds still to fly, as QGroundControl reads them
    with page.expect_download() as download:
        page.click("#dl-missions")
    path = tmp_path / "missions.zip"
    download.value.save_as(path)
    archive = zipfile.ZipFile(io.BytesIO(path.read_bytes()))
    plans = [n for n in archive.namelist() if n.endswith(".plan")]
    assert plans and all(n.startswith("qgc/") for n in plans)
    flights_left = sum(1 for d in job["plan"]["tours"] for k, r in enumerate(d["rounds"])
                       if r and k >= 1)
    assert len(plans) == flights_left
    for name in plans:
        data = json.loads(archive.read(name))
        assert data["fileType"] == "Plan" and data["mission"]["items"]
        fences = data["geoFence"]["polygons"]
        assert any(not f["inclusion"] for f in fences)  # the zone drawn, as an exclusion
    # a tablet-sized window: the layout stacks, the Plan button stays reachable
    page.set_viewport_size({"width": 768, "height": 1024})
    page.locator("#plan").scroll_into_view_if_needed()
    assert page.locator("#plan").is_visible()
    assert page.locator("#map").bounding_box()["height"] > 300
    assert errors == []
    page.close()


def test_hostile_ids_stay_text(server, browser, tmp_path):
    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario

    scenario = scenario_to_dict(generate_scenario("fig1", seed=2, targets=12))
    scenario["name"] = "<img src=x onerror=window.__pwned=1>"
    scenario["drones"][0]["id"] = "<script>window.__pwned=2</script>"
    scenario["targets"][0]["id"] = "<b onmouseover=window.__pwned=3>t</b>"
    path = tmp_path / "hostile.json"
    path.write_text(json.dumps(scenario))
    page = _open(browser, server, path, "12 targets")
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    # hover every target and depot: tooltips show the ids as text
    for marker in page.locator(".leaflet-overlay-pane path.leaflet-interactive").all()[:40]:
        try:
            marker.hover(timeout=500)
        except pw.Error:
            pass
    assert page.evaluate("window.__pwned") is None
    assert page.locator("img[src=x], #side b, .leaflet-tooltip b").count() == 0
    assert "<script>window.__pwned=2</script>" in page.locator("#drones").text_content()
    page.close()


def test_missions_without_a_map_origin_say_so_then_take_one(server, browser, tmp_path):
    """A planar scenario planned with no origin: Missions shows why it cannot
    download; the origin typed afterwards serves that same job."""
    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario

    path = tmp_path / "planar.json"
    path.write_text(json.dumps(scenario_to_dict(generate_scenario("fig1", seed=3,
                                                                   targets=10))))
    page = _open(browser, server, path, "10 targets", downloads=True)  # loaded first
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    page.click("#dl-missions")
    pw.expect(page.locator("#message")).to_contain_text("missions need a map origin")
    page.fill("#origin", "8.54, 47.37")
    with page.expect_download() as download:
        page.click("#dl-missions")
    saved = tmp_path / "m.zip"
    download.value.save_as(saved)
    assert any(n.endswith(".plan") for n in zipfile.ZipFile(saved).namelist())
    page.close()


def test_wind_inputs_draw_an_arrow_and_plans_hold_in_the_wind(server, browser, tmp_path):
    """Wind speed and direction typed on the page: an arrow on the map points
    where the air goes, the stored scenario carries the wind, and the plan
    passes the checker in it."""
    from earlybird.check import check_plan
    from earlybird.io.formats import scenario_from_dict, scenario_to_dict
    from earlybird.model.generate import generate_scenario

    path = tmp_path / "calm.json"
    path.write_text(json.dumps(scenario_to_dict(generate_scenario("fig1", seed=4,
                                                                   targets=20))))
    page = _open(browser, server, path, "20 targets")
    assert page.locator(".wind-arrow").is_hidden()
    page.fill("#wind-speed", "5")
    page.fill("#wind-from", "250")
    page.locator("#wind-from").dispatch_event("change")
    pw.expect(page.locator(".wind-arrow")).to_be_visible()
    pw.expect(page.locator(".wind-arrow")).to_contain_text("5 m/s from 250")
    # the arrow points where the air goes: from 250 deg, towards 70 deg
    assert "rotate(70deg)" in page.locator(".wind-shaft").get_attribute("style")
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    job = _api(server, "/api/jobs")[0]
    stored = _api(server, f"/api/scenarios/{job['scenario_id']}")
    assert stored["wind"] == {"speed_mps": 5.0, "from_deg": 250.0}
    plan = _api(server, f"/api/jobs/{job['id']}")["plan"]
    scenario = scenario_from_dict(stored)
    assert scenario.windy and check_plan(scenario, plan).ok
    # a forecast error: eight members as RoundWind.spread makes them; set again, they
    # are replaced, not added to
    from earlybird.model.wind import RoundWind, WindVector

    for error in ("3", "2"):
        page.fill("#wind-error", error)
        page.locator("#wind-error").dispatch_event("change")
    pw.expect(page.locator("#wind-note")).to_contain_text("8 members for the forecast error")
    first = job["id"]
    page.click("#plan")
    for _ in range(600):  # the second job, done
        job = _api(server, "/api/jobs")[0]
        if job["id"] != first and job["status"] == "done":
            break
        time.sleep(0.1)
    assert job["id"] != first and job["status"] == "done"
    stored = _api(server, f"/api/scenarios/{job['scenario_id']}")
    expected = RoundWind(WindVector(5.0, 250.0)).spread(2.0).ensemble
    assert [(m["speed_mps"], m["from_deg"]) for m in stored["wind"]["ensemble"]] == [
        (m.speed_mps, m.from_deg) for m in expected]  # the server's: the same numbers
    assert check_plan(scenario_from_dict(stored), _api(server, f"/api/jobs/{job['id']}")["plan"]).ok
    page.fill("#wind-speed", "-3")
    page.locator("#wind-speed").dispatch_event("change")
    pw.expect(page.locator("#wind-note")).to_contain_text("a speed >= 0")
    page.close()


def test_flight_logs_tick_what_a_round_really_inspected(server, browser, tmp_path):
    """Between rounds, the round's logs (here: drone u2 turned back after two
    targets) untick what its flight did not inspect."""
    from earlybird.io.flightlogs import write_tlog
    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario
    from tests.operations.test_logs import _fly

    s = generate_scenario("fig1", seed=3, targets=80, drones=3, rounds=3)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario_to_dict(s)))
    page = _open(browser, server, path, "80 targets")  # loaded first
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    job = _api(server, "/api/jobs")[0]
    plan = _api(server, f"/api/jobs/{job['id']}")["plan"]
    ids = {t.id: i for i, t in enumerate(s.targets)}
    second = [ids[t] for t in plan["tours"][1]["rounds"][0]]
    t, xy, v, p, air = _fly(s, 1, second, stop_after=2)
    write_tlog(tmp_path / "u2.tlog", t, xy, v, power_w=p, armed=air, system_id=2,
               wind=np.tile([2.0, 1.0], (len(t), 1)))  # it measured 2.2 m/s from 243 deg
    pw.expect(page.locator("#between")).to_be_visible()
    page.set_input_files("#round-logs", str(tmp_path / "u2.tlog"))
    pw.expect(page.locator("#logs-note")).to_contain_text("1 flights read", timeout=30_000)
    boxes = page.locator('fieldset[data-drone="u2"] input[data-target]')
    ticked = [b.get_attribute("data-target") for b in boxes.all() if b.is_checked()]
    assert ticked == plan["tours"][1]["rounds"][0][:2]
    # the wind the log measured, offered for the rounds left: ticked, the replan plans in it
    pw.expect(page.locator("#logs-wind-box")).to_contain_text("the logs measured 2.2 m/s")
    page.check("#logs-wind")
    page.fill("#wind-error", "1")  # and the forecast error's members around it (the server's)
    first_job = page.evaluate("state.job.id")
    page.click("#replan")
    page.wait_for_function("(old) => state.job && state.job.id !== old", arg=first_job,
                           timeout=60_000)
    pw.expect(page.locator("#progress")).to_contain_text("done", timeout=60_000)
    job = _api(server, f"/api/jobs/{page.evaluate('state.job.id')}")
    wind = _api(server, f"/api/scenarios/{job['result_scenario_id']}")["wind"]
    later = wind["by_round"][1]
    assert later["speed_mps"] == pytest.approx(np.hypot(2.0, 1.0), abs=0.01)
    from earlybird.model.wind import RoundWind, WindVector

    spread = RoundWind(WindVector(later["speed_mps"], later["from_deg"])).spread(1.0).ensemble
    assert [(m["speed_mps"], m["from_deg"]) for m in later["ensemble"]] == [
        (pytest.approx(m.speed_mps, abs=1e-9), pytest.approx(m.from_deg, abs=1e-9))
        for m in spread]
    assert wind["by_round"][0]["speed_mps"] == 0  # round 1 keeps the still air it had
    assert job["summary"]["check"] == "OK"
    # the page shows the wind the rounds left are planned in, not the old one
    pw.expect(page.locator("#wind-note")).to_contain_text("rounds 2 on are planned in 2.2 m/s")
    pw.expect(page.locator(".wind-arrow")).to_contain_text("2.2 m/s from 243")
    page.close()


def test_targets_no_drone_can_reach_are_named_and_nothing_reachable_is_said(server, browser,
                                                                          tmp_path):
    """The page names the unreachable targets as the command line does, and a
    plan that can reach nothing says why (a battery in the wrong units)."""
    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario

    data = scenario_to_dict(generate_scenario("fig1", seed=4, targets=20))
    data["targets"][0]["xy"] = [90_000.0, 0.0]
    path = tmp_path / "far.json"
    path.write_text(json.dumps(data))
    page = _open(browser, server, path, "20 targets")
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    pw.expect(page.locator("#metrics")).to_contain_text("1 targets no drone can reach and "
                                                        "return from (t1)")
    for drone in data["drones"]:
        drone["battery"] = 1.0  # a battery in Wh where the model counts seconds and metres
    weak = tmp_path / "weak.json"
    weak.write_text(json.dumps(data))
    page.set_input_files("#file", str(weak))
    pw.expect(page.locator("#message")).to_contain_text("loaded")
    page.click("#plan")
    pw.expect(page.locator("#message")).to_contain_text("no target is reachable",
                                                        timeout=60_000)
    pw.expect(page.locator("#message")).to_contain_text("energy model's units")
    page.close()


def test_energy_calibrated_from_logs_becomes_the_scenario_model(server, browser, tmp_path):
    """Energy model: flight logs fitted in J (180 W hovering, 25 J/m), the fit
    shown, and "Use the linear fit" makes it the model the next plan sends."""
    from earlybird.io.flightlogs import write_tlog
    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario
    from tests.operations.test_logs import _linear_power, _survey

    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario_to_dict(generate_scenario("fig1", seed=2,
                                                                   targets=6))))
    logs = []
    for k, minutes in enumerate((8, 5)):
        t, xy, v, p, air = _survey(k, minutes, _linear_power(180.0, 25.0))
        logs.append(tmp_path / f"f{k}.tlog")
        write_tlog(logs[-1], t, xy, v, power_w=p, armed=air)
    page = _open(browser, server, path, "6 targets", height=900)
    page.click("#energy-box summary")
    pw.expect(page.locator("#energy-now")).to_contain_text("linear: 1 per hover second")
    page.select_option("#cal-units", "J")
    page.set_input_files("#cal-logs", [str(p) for p in logs])
    pw.expect(page.locator("#cal-note")).to_contain_text("2 flights", timeout=30_000)
    pw.expect(page.locator("#cal-note")).to_contain_text("J/s hovering")
    page.click("#use-linear")
    pw.expect(page.locator("#message")).to_contain_text("batteries are now read in J")
    hover = float(page.input_value("#e-hover"))
    assert hover == pytest.approx(180.0, rel=0.05)
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    job = _api(server, "/api/jobs")[0]
    energy = _api(server, f"/api/scenarios/{job['scenario_id']}")["energy"]
    assert energy["model"] == "linear"
    assert energy["hover_cost"] == pytest.approx(hover)
    assert energy["distance_cost"] == pytest.approx(25.0, rel=0.05)
    page.close()


def test_the_field_guide_example_loads_with_its_settings_file(server, browser):
    """GeoJSON whose depots name a profile needs its settings file (TOML, read by the
    server as the command line reads --settings): refused without it, loaded again
    when it is chosen, with the camera's height and the forecast error's members."""
    page = browser.new_page(viewport={"width": 1366, "height": 768})
    page.goto(server)
    pw.expect(page.locator("#server")).to_contain_text("v")
    page.set_input_files("#file", str(REPO / "examples" / "field-area.geojson"))
    pw.expect(page.locator("#message")).to_contain_text("unknown drone profile 'quad'")
    page.click("#geo-settings summary")
    page.set_input_files("#settings-file", str(REPO / "examples" / "field-settings.toml"))
    pw.expect(page.locator("#scn-summary")).to_contain_text("103 targets, 3 drones, 8 rounds",
                                                            timeout=30_000)
    pw.expect(page.locator("#settings-note")).to_contain_text("field-settings.toml gives")
    # the settings' forecast error made the eight members: the box says so, and typing
    # it again replaces them rather than adding eight more
    pw.expect(page.locator("#wind-note")).to_contain_text("8 members for the forecast error")
    assert page.input_value("#wind-error") == "2"
    page.fill("#wind-error", "2")
    page.locator("#wind-error").dispatch_event("change")
    assert page.evaluate("state.scenario.wind.ensemble.length") == 8
    assert page.evaluate("state.scenario.areas[0].altitude_m") == 60
    page.close()


def test_a_search_area_drawn_on_the_map_is_planned_as_points(server, browser, tmp_path):
    """Draw a search area with its priority and footprint: the plan covers
    its inspection points (made by the server) and the area is listed."""
    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario

    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario_to_dict(generate_scenario("fig1", seed=5,
                                                                   targets=5))))
    page = _open(browser, server, path, "5 targets")
    page.click('[data-tool="area"]')
    pw.expect(page.locator("#area-tools")).to_be_visible()
    page.fill("#area-value", "7")
    page.fill("#area-footprint", "60")
    page.fill("#area-altitude", "75")
    box = page.locator("#map").bounding_box()
    for fx, fy in ((0.42, 0.42), (0.58, 0.42), (0.58, 0.58), (0.42, 0.58)):
        page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
    page.click("#finish-shape")
    pw.expect(page.locator("#areas")).to_contain_text(
        "area area1: value 7, footprint 60 m at 75 m")
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    job = _api(server, "/api/jobs")[0]
    stored = _api(server, f"/api/scenarios/{job['scenario_id']}")
    points = [t for t in stored["targets"] if t.get("area") == "area1"]
    assert points and abs(sum(t["value"] for t in points) - 7.0) < 1e-6
    assert stored["areas"][0]["altitude_m"] == 75
    plan = _api(server, f"/api/jobs/{job['id']}")["plan"]
    flown = {t for d in plan["tours"] for f in d["rounds"] for t in f}
    assert {t["id"] for t in points} & flown
    page.close()


def test_a_landing_point_placed_on_the_map_ends_the_flights_and_missions_land_there(
        server, browser, tmp_path):
    """Issue 36 on the page: "Elsewhere" for a drone, a click on the map puts
    the landing point of every drone launched there; it is drawn (a mark, a
    dashed link to the launch point), dragged in "Move corners", and the plan's
    flights end there; the missions land there (MAV_CMD_NAV_LAND, which
    pymavlink's WPL reader takes) and the GeoJSON carries a landing Point
    naming its depot; "Home" takes it away again."""
    from pymavlink import mavwp

    from earlybird.io.formats import scenario_to_dict
    from earlybird.model.generate import generate_scenario

    scenario = scenario_to_dict(generate_scenario("fig1", seed=5, targets=30))
    scenario["geo"] = {"projection": "aeqd", "lon_0": 8.54, "lat_0": 47.37}
    path = tmp_path / "away.json"
    path.write_text(json.dumps(scenario))
    page = _open(browser, server, path, "30 targets", downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    first = page.evaluate("state.scenario.drones[0]")
    shared = page.evaluate(f"state.scenario.drones.filter(d => String(d.depot) === "
                           f"'{','.join(map(str, first['depot']))}').map(d => d.id)")
    page.click(f"[aria-label='place the landing point of {first['id']}']")
    pw.expect(page.locator("#landing-note")).to_contain_text(first["id"])
    box = page.locator("#map").bounding_box()
    page.mouse.click(box["x"] + box["width"] * 0.8, box["y"] + box["height"] * 0.2)
    landings = page.evaluate("state.scenario.drones.map(d => d.landing || null)")
    ids = page.evaluate("state.scenario.drones.map(d => d.id)")
    placed = [d for d, xy in zip(ids, landings, strict=True) if xy is not None]
    assert placed == shared  # the drones launched there, no other
    spot = landings[ids.index(first["id"])]
    assert spot != first["depot"]
    pw.expect(page.locator(".landing-mark")).to_have_count(1)
    pw.expect(page.locator("#landing-note")).to_have_text("")
    # dragged in "Move corners": it moves, right and up
    page.click("[data-tool=edit]")
    mark = page.locator(".landing-mark").bounding_box()
    page.mouse.move(mark["x"] + 7, mark["y"] + 7)
    page.mouse.down()
    page.mouse.move(mark["x"] + 27, mark["y"] - 13, steps=5)
    page.mouse.up()
    moved = page.evaluate(f"state.scenario.drones[{ids.index(first['id'])}].landing")
    assert moved[0] > spot[0] and moved[1] > spot[1]
    page.click("[data-tool=pan]")
    page.click("#plan")
    pw.expect(page.locator("#result")).to_be_visible(timeout=60_000)
    pw.expect(page.locator("#progress")).to_contain_text("done")
    job = _api(server, f"/api/jobs/{page.evaluate('state.job.id')}")
    assert job["summary"]["check"] == "OK"
    flights = _api(server, f"/api/jobs/{job['id']}/flights")["flights"]
    away = [f for f in flights if f["drone"] in placed]
    assert away and all(np.allclose(f["polyline"][-1], moved, atol=0.01) for f in away)
    assert all(np.allclose(f["polyline"][0], first["depot"], atol=0.01) for f in away)
    with page.expect_download() as download:
        page.click("#dl-missions")
    saved = tmp_path / "m.zip"
    download.value.save_as(saved)
    archive = zipfile.ZipFile(saved)
    lands = 0
    for name in archive.namelist():
        if not name.endswith(".waypoints") or not any(f"{d}" in name for d in placed):
            continue
        (tmp_path / "one.waypoints").write_bytes(archive.read(name))
        loader = mavwp.MAVWPLoader()
        loader.load(str(tmp_path / "one.waypoints"))
        last = loader.wp(loader.count() - 1)
        assert last.command == 21  # MAV_CMD_NAV_LAND
        lands += 1
    assert lands == len(away)
    geo = json.loads(next(archive.read(n) for n in archive.namelist()
                          if n.endswith(".geojson")))
    points = [f["properties"] for f in geo["features"]
              if f["properties"].get("role") == "landing"]
    assert points and {p["depot"] for p in points} <= {
        f["properties"]["id"] for f in geo["features"] if f["properties"].get("role") == "depot"}
    # "Home": they land at their launch point again
    page.click(f"[aria-label='{first['id']} lands at its launch point']")
    assert page.evaluate("state.scenario.drones.every(d => !d.landing)")
    pw.expect(page.locator(".landing-mark")).to_have_count(0)
    assert errors == []
    page.close()
