"""Terrain in the web planner, in a real browser: a GeoJSON map with its
settings file and its DEM uploaded, the relief shaded on the map, the
server's basemap (serve --basemap) under it, and the profile of a flight."""

from __future__ import annotations

import time

import pytest

from tests.conftest import CHROMIUM, REPO, serve_process, write_mbtiles

try:
    import playwright.sync_api as pw
except ImportError:
    pw = None

pytestmark = pytest.mark.browser("playwright")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
        "--disable-background-networking"]
EXAMPLE = REPO / "examples" / "terrain"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    folder = tmp_path_factory.mktemp("terrain-serve")
    tiles = folder / "tiles.mbtiles"
    write_mbtiles(tiles, -97.50, 32.71, -97.39, 32.82)
    yield from serve_process(folder / "data", "--basemap", str(tiles))


def test_a_dem_upload_shows_relief_a_basemap_and_flight_profiles(server):
    with pw.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1366, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto(server)
        pw.expect(page.locator("#server")).to_contain_text("v")
        page.click("#geo-settings summary")
        page.set_input_files("#settings-file", str(EXAMPLE / "hills.toml"))
        page.set_input_files("#dem-file", str(EXAMPLE / "dem.tif"))
        pw.expect(page.locator("#dem-note")).to_contain_text("dem.tif")
        page.set_input_files("#file", str(EXAMPLE / "hills.geojson"))
        pw.expect(page.locator("#scn-summary")).to_contain_text("799 targets")
        assert page.evaluate("state.scenario.terrain.agl_m") == 60
        relief = page.locator("img.relief")
        pw.expect(relief).to_have_count(1)
        basemap = page.locator("img.basemap")
        pw.expect(basemap).to_have_count(1)
        ends = time.monotonic() + 30  # (wait_for_function evaluates a string: the CSP refuses)
        while page.evaluate("document.querySelector('img.basemap').naturalWidth") == 0:
            assert time.monotonic() < ends, "the basemap did not load"
            time.sleep(0.2)
        assert page.evaluate("document.querySelector('img.relief').naturalWidth") > 0
        page.click("#plan")
        pw.expect(page.locator("#result")).to_be_visible(timeout=120_000)
        pw.expect(page.locator("#progress")).to_contain_text("done", timeout=120_000)
        # click a flight: its profile (ground and drone) appears
        page.evaluate("""() => { const f = state.flights[0];
            import('/static/terrain.js').then(m => m.showProfile(f)); }""")
        pw.expect(page.locator("#profile-box")).to_be_visible()
        assert page.locator("#profile polygon.ground").count() == 1
        assert page.locator("#profile polyline.drone-height").count() == 1
        pw.expect(page.locator("#profile-text")).to_contain_text("flown 60 m above it")
        assert errors == []
        browser.close()
