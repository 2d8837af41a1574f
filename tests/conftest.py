"""Shared scenario builders for the tests."""

from __future__ import annotations

import itertools
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from earlybird.model.energy import LinearEnergy
from earlybird.model.generate import generate_scenario
from earlybird.model.scenario import Drone, Scenario, Target

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
BROWSER_REQUIRED = os.environ.get("EARLYBIRD_REQUIRE_BROWSER") == "1"


def _playwright_missing() -> bool:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return True
    return False


def pytest_collection_modifyitems(config, items):
    """Tests marked ``browser`` need Debian's Chromium (and Playwright). Under
    ``make test`` (EARLYBIRD_REQUIRE_BROWSER=1) a missing browser fails them:
    the page must not go untested in CI behind a skip line; a bare ``pytest``
    on a machine without Chromium skips them."""
    marked = [item for item in items if item.get_closest_marker("browser")]
    if not marked:
        return
    missing = []
    if CHROMIUM is None:
        missing.append("Debian's chromium (make test installs it as root: apt-get install "
                       "chromium)")
    if any("playwright" in item.get_closest_marker("browser").args for item in marked) \
            and _playwright_missing():
        missing.append("playwright (requirements-dev.lock)")
    if not missing:
        return
    why = "needs " + " and ".join(missing)
    for item in marked:
        if BROWSER_REQUIRED:
            item.user_properties.append(("browser_missing", why))
        else:
            item.add_marker(pytest.mark.skip(reason=why))


@pytest.fixture(autouse=True)
def _browser_present(request):
    """Under ``make test`` a browser test with no browser is a failure."""
    marker = request.node.get_closest_marker("browser")
    if marker is not None and BROWSER_REQUIRED:
        missing = dict(request.node.user_properties).get("browser_missing")
        if missing:
            pytest.fail(f"the page cannot be tested: {missing}", pytrace=False)


def make_scenario(
    targets: list[tuple[float, float]],
    depots: list[tuple[float, float]],
    battery: float | list[float] = 100.0,
    rounds: int = 2,
    weights: str | tuple[float, ...] = "ac",
    hover_s: float = 0.0,
    values: list[float] | None = None,
    speed_mps: float = 1.0,
    recharge_s: float = 0.0,
    energy: LinearEnergy | None = None,
) -> Scenario:
    batteries = battery if isinstance(battery, list) else [battery] * len(depots)
    return Scenario(
        drones=tuple(
            Drone(f"u{k + 1}", (float(x), float(y)), float(b), speed_mps)
            for k, ((x, y), b) in enumerate(zip(depots, batteries, strict=True))
        ),
        targets=tuple(
            Target(f"t{i + 1}", (float(x), float(y)), hover_s,
                   1.0 if values is None else values[i])
            for i, (x, y) in enumerate(targets)
        ),
        rounds=rounds,
        weights=weights,
        energy=energy or LinearEnergy(),
        recharge_s=recharge_s,
        name="test",
    )


def random_scenario(seed: int, targets: int = 12, drones: int = 2, rounds: int = 3,
                    weights: str | tuple[float, ...] = "ac", values: bool = False,
                    heterogeneous: bool = False) -> Scenario:
    """A small random scenario; batteries chosen so that several rounds matter."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, size=(targets, 2))
    depots = [(100.0 * (k + 0.5) / drones, -10.0) for k in range(drones)]
    battery = [float(rng.uniform(150, 300)) if heterogeneous else 220.0
               for _ in range(drones)]
    vals = rng.integers(1, 4, size=targets).astype(float).tolist() if values else None
    return make_scenario(
        [tuple(p) for p in xy], depots, battery=battery, rounds=rounds,
        weights=weights, hover_s=2.0, values=vals,
        speed_mps=[2.0, 3.0][0],
    )


@pytest.fixture
def paper_small() -> Scenario:
    return generate_scenario("paper", seed=3, targets=120)


@pytest.fixture
def write_json(tmp_path: Path):
    def write(name: str, data: object) -> Path:
        path = tmp_path / name
        path.write_text(json.dumps(data))
        return path
    return write


def zoned_scenario(seed: int, targets: int = 14, drones: int = 2, rounds: int = 3,
                   boundary: bool = False) -> Scenario:
    """:func:`random_scenario` with two no-fly zones (a square and a U, which
    traps its inside) over the target area, one target inside a zone, one on
    a zone's edge; with ``boundary``, an L-shaped operating area too."""
    from dataclasses import replace

    from earlybird.model.airspace import Airspace, Zone

    base = random_scenario(seed, targets=targets, drones=drones, rounds=rounds)
    square = Zone("square", ((20.0, 20.0), (45.0, 20.0), (45.0, 45.0), (20.0, 45.0)))
    u_shape = Zone("u", ((55.0, 50.0), (90.0, 50.0), (90.0, 85.0), (82.0, 85.0),
                         (82.0, 58.0), (63.0, 58.0), (63.0, 85.0), (55.0, 85.0)))
    ring = ((-20.0, -30.0), (120.0, -30.0), (120.0, 120.0), (40.0, 120.0), (40.0, 90.0),
            (-20.0, 90.0)) if boundary else None  # the corner (40, 90) is reflex
    airspace = Airspace(no_fly=(square, u_shape), boundary=ring)
    moved = []
    for t in base.targets:  # the random targets clear of the zones, then two chosen ones
        x, y = t.xy
        while airspace.blocking_zone([(x, y)])[0] is not None or (
                not boundary and 40 > x and y > 90):
            x, y = (x * 7.3 + 11.0) % 100.0, (y * 3.1 + 17.0) % 100.0
        moved.append(replace(t, xy=(x, y)))
    moved[2] = replace(moved[2], xy=(20.0, 95.0))  # outside the boundary, when there is one
    moved[0] = replace(moved[0], xy=(30.0, 30.0))  # inside the square: unreachable
    moved[1] = replace(moved[1], xy=(45.0, 32.0))  # on the square's edge: reachable
    return replace(base, targets=tuple(moved), airspace=airspace,
                   name=f"zoned-{seed}" + ("-boundary" if boundary else ""))


def written_case(tmp_path: Path, s: Scenario, plan: object) -> tuple[Path, Path]:
    """``s`` and ``plan`` (a solver's Result) as files in ``tmp_path``, for
    the command line: (scenario path, plan path)."""
    from earlybird.io.formats import write_plan, write_scenario

    scn, p = tmp_path / "s.json", tmp_path / "p.json"
    write_scenario(s, scn)
    write_plan(plan, s, p)
    return scn, p


def feasible_flights(s: Scenario) -> list[list[np.ndarray]]:
    """Every battery-feasible target set of each drone, flown in its best order
    (exhaustive: for scenarios of a handful of targets; in wind, feasible
    under every member, for scenarios without ``by_round``)."""
    from earlybird.model.metrics import flight_stats

    # A superset of an infeasible set is infeasible when shortcutting a stop
    # never costs more (the triangle inequality: still air, uniform wind,
    # shortest paths around zones); an airspeed limit breaks it (a shortcut
    # may need more airspeed than the legs it replaces), and so does terrain
    # (a detour round a hill may climb less than the leg over it): then every set.
    prune = all(d.max_airspeed_mps is None for d in s.drones) and s.terrain is None
    out = []
    for u in range(s.num_drones):
        per = []
        feasible: set[tuple[int, ...]] = {()}
        for k in range(1, s.num_targets + 1):
            for subset in itertools.combinations(range(s.num_targets), k):
                if prune and any(subset[:j] + subset[j + 1:] not in feasible for j in range(k)):
                    continue
                # worst_energy: the energy in still air, the largest over the
                # forecast's members in wind (one forecast for every round)
                best = min(itertools.permutations(subset),
                           key=lambda order: flight_stats(s, u, order).worst_energy)
                if flight_stats(s, u, best).worst_energy <= s.drones[u].battery:
                    per.append(np.array(best))
                    feasible.add(subset)
        out.append(per)
    return out


def mavsdk_import(folder: Path) -> list[dict]:
    """Import every .plan in ``folder`` with MAVSDK (tests/clients/mavsdk_import.py):
    one record per file (its name, commands and param 4)."""
    script = Path(__file__).parent / "clients" / "mavsdk_import.py"
    proc = subprocess.run([sys.executable, str(script), str(folder)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


_OPTIMA: dict[str, float] = {}


def exhaustive_optimum(s: Scenario) -> float:
    """The best W(N) over all plans: an exact ILP over every feasible target set
    of each drone (in its best order), any set per drone and round. Kept per
    scenario (by its file form) for the session: several tests parametrised
    over other things ask for the same optimum (about 10 s each)."""
    from earlybird.io.formats import scenario_to_dict
    from earlybird.solvers.opt import solve_opt

    key = json.dumps(scenario_to_dict(s), sort_keys=True)
    if key not in _OPTIMA:
        _OPTIMA[key] = solve_opt(s, flights=feasible_flights(s)).objective
    return _OPTIMA[key]


def write_mbtiles(path: Path, lon0: float, lat0: float, lon1: float, lat1: float,
                  zooms: tuple[int, ...] = (12, 13), fmt: str = "png") -> None:
    """A raster MBTiles archive over the lon/lat box: each tile a flat colour
    from its (x, y), with a blue line across its middle (what a test can find
    in the warped picture)."""
    import io
    import math
    import sqlite3

    from PIL import Image, ImageDraw

    def tile(lon: float, lat: float, z: int) -> tuple[float, float]:
        n = 2 ** z
        y = (1 - math.log(math.tan(math.radians(lat)) + 1 / math.cos(math.radians(lat)))
             / math.pi) / 2 * n
        return (lon + 180) / 360 * n, y

    con = sqlite3.connect(path)
    con.execute("CREATE TABLE metadata (name text, value text)")
    con.execute("CREATE TABLE tiles (zoom_level integer, tile_column integer, "
                "tile_row integer, tile_data blob)")
    con.executemany("INSERT INTO metadata VALUES (?, ?)", [("name", "test"), ("format", fmt)])
    for z in zooms:
        xa, ya = tile(lon0, lat1, z)
        xb, yb = tile(lon1, lat0, z)
        for x in range(int(xa), int(xb) + 1):
            for y in range(int(ya), int(yb) + 1):
                im = Image.new("RGB", (256, 256), ((x * 53) % 200 + 40, (y * 97) % 200 + 40, 180))
                ImageDraw.Draw(im).line([(0, 128), (256, 128)], fill=(0, 0, 255), width=8)
                data = io.BytesIO()
                im.save(data, format="PNG")
                con.execute("INSERT INTO tiles VALUES (?, ?, ?, ?)",
                            (z, x, 2 ** z - 1 - y, data.getvalue()))
    con.commit()
    con.close()


def serve_process(data: Path, *extra: str):
    """``earlybird serve`` in its own process on a free port, storing under
    ``data`` (``extra``: more options): a generator yielding its URL once it
    answers, stopping it after (for module fixtures)."""
    import socket
    import time
    import urllib.request

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "earlybird.cli", "serve", "--port", str(port),
                             "--data", str(data), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}"
    ends = time.monotonic() + 60
    while time.monotonic() < ends:
        try:
            with urllib.request.urlopen(f"{url}/api/health", timeout=1) as r:
                if json.load(r)["ok"]:
                    break
        except OSError:
            time.sleep(0.2)
    else:
        proc.kill()
        raise AssertionError(f"earlybird serve did not start: {proc.stdout.read()}")
    yield url
    proc.terminate()
    proc.wait(timeout=20)
