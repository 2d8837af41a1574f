#!/usr/bin/env python3
"""Disaster-sized maps (issue 34): whole processes, side by side with the
tools a team would use instead.

The maps are :mod:`scale_maps`' (a GeoJSON map and its settings, as a user
brings them). For each: ``convert`` and ``plan --time-limit T`` as whole
processes (wall time and peak memory), ``check`` of the plan, and beside it

- the sector sweep (``../shared/peers/sector_sweep.py``: each drone sweeps
  its nearest sector in lanes, cut by battery under every member; it knows
  no zones, so it runs on zone-free maps only);
- a Boustrophedon cell decomposition (trajgenpy 0.3.1, the ``bench`` extra:
  each drone's sector, the Voronoi cell of its depot in the area minus the
  zones, decomposed into cells, each swept in lanes 1.5 r apart; the
  drone's points in the order its lanes pass them, cut by battery under
  every member as the sweep cuts them);
- earlybird's own plan of the same map in still air (the cost of the wind).

On maps with zones the plan is also exported (``export --format qgc``, a
whole process) and every mission's path, from its planned home through its
waypoints and back, is measured against the map's own zones (as drawn, not
as buffered) with shapely in an azimuthal equidistant projection (pyproj):
the least distance any mission comes to a zone, and how many segments
enter one (must be none).

Every plan is checked by ``earlybird check`` (the peers' plans carry no
metrics: they are recomputed from the tours). Small instances must not get
slower: ``--reference COMMIT`` plans paper-650 with the defaults and
replans it after round 1 with the current tree and with COMMIT (a git
worktree), alternately, as whole processes.

Results go to ``benchmarks/results/scale.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _measure import reference_tree, run_child  # noqa: E402
from scale_maps import write  # noqa: E402

REPO = HERE.parent
PEERS = REPO.parent / "shared" / "peers"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]
GNU_TIME = "/usr/bin/time"
TURN = 0.37
"""Radians the map is turned by for trajgenpy (:func:`_trajgenpy`)."""


def _earlybird(*args: str, src: Path | None = None) -> tuple[float, float, str]:
    """Wall seconds, peak memory (MiB) and stdout of one earlybird process.

    The peak comes from GNU time where the machine has it: a child forked
    from this process (which holds scenarios of its own) would count this
    process's pages as its own in ``getrusage``."""
    env = None if src is None else {**os.environ, "PYTHONPATH": str(src)}
    if env is None and Path(GNU_TIME).exists():
        started = time.perf_counter()
        done = subprocess.run([GNU_TIME, "-f", "%M", *EARLYBIRD, *args], capture_output=True,
                              text=True)
        wall = time.perf_counter() - started
        if done.returncode != 0:  # (GNU time's own line last)
            said = "\n".join(done.stderr.strip().splitlines()[:-1])
            raise RuntimeError(f"{' '.join(args[:2])} exited {done.returncode}: {said}")
        return wall, float(done.stderr.strip().splitlines()[-1]) / 1024, done.stdout
    if env is None:
        return run_child([*EARLYBIRD, *args])
    started = time.perf_counter()
    done = subprocess.run([*EARLYBIRD, *args], capture_output=True, text=True, env=env,
                          check=True)
    return time.perf_counter() - started, float("nan"), done.stdout


def _metrics(scenario: Path, tours_by_id: list[list[list[str]]] | None, plan: Path | None
             ) -> dict:
    """Coverage of a plan, recomputed from the scenario and the tours alone
    (the checker's referee), and whether every flight fits."""
    from earlybird.check import check_plan
    from earlybird.io.formats import read_scenario
    from earlybird.model.metrics import compute_metrics
    from earlybird.model.plan import Status
    from earlybird.solvers._result import solver_result

    s = read_scenario(scenario)
    if tours_by_id is None:
        data = json.loads(plan.read_text())
        tours_by_id = [t["rounds"] for t in data["tours"]]
    index = {t.id: i for i, t in enumerate(s.targets)}
    tours = [[[index[t] for t in f] for f in rounds] for rounds in tours_by_id]
    tours = [r + [[]] * (s.rounds - len(r)) for r in tours]
    m = compute_metrics(s, tours)
    report = check_plan(s, solver_result(s, tours, solver="peer", status=Status.FEASIBLE,
                                         runtime_s={}).plan)
    seen = np.cumsum(m.new_per_round) / max(1, s.num_targets)
    return {"ac": m.accumulative_coverage, "w": m.weighted_coverage,
            "covered": int(np.sum(m.new_per_round)), "targets": s.num_targets,
            "half": int(np.searchsorted(seen, 0.5) + 1), "ok": report.ok,
            "problems": [str(p) for p in report.problems[:3]]}


def _sector_sweep(scenario: Path, out: Path) -> dict:
    started = time.perf_counter()
    subprocess.run([sys.executable, str(PEERS / "sector_sweep.py"), str(scenario), "-o",
                    str(out)], check=True)
    seconds = time.perf_counter() - started
    data = json.loads(out.read_text())
    return {**_metrics(scenario, [t["rounds"] for t in data["tours"]], None), "s": seconds}


def _trajgenpy(scenario: Path) -> dict | None:
    """The Boustrophedon cell decomposition baseline (module docstring), or
    None without trajgenpy."""
    try:
        import shapely
        from shapely.affinity import rotate
        from shapely.geometry.polygon import orient
        from trajgenpy.Geometries import decompose_polygon, generate_sweep_pattern
    except ImportError:
        return None
    from earlybird.io.formats import read_scenario
    from earlybird.tours.sweep import _cut

    started = time.perf_counter()
    s = read_scenario(scenario)
    area = shapely.union_all([shapely.Polygon(a.polygon) for a in s.areas]).buffer(0)
    zones = (shapely.union_all([shapely.Polygon(z.polygon) for z in s.airspace.no_fly])
             if s.airspace is not None and s.airspace.no_fly else None)
    depots = shapely.MultiPoint([tuple(d.depot) for d in s.drones])
    cells = shapely.get_parts(shapely.voronoi_polygons(depots, extend_to=area.envelope.buffer(
        1e4)))
    radius = min(a.footprint_m for a in s.areas) / 2
    xy = s.target_xy
    tours: list[list[list[int]]] = []
    owner = np.argmin(np.hypot(xy[:, None, 0] - s.depot_xy[None, :, 0],
                               xy[:, None, 1] - s.depot_xy[None, :, 1]), axis=1)
    for u, drone in enumerate(s.drones):
        depot = shapely.Point(drone.depot)
        cell = min(cells, key=lambda c: c.distance(depot))  # (the one holding it)
        sector = cell.intersection(area)
        path: list[tuple[float, float]] = []
        for polygon in sorted(shapely.get_parts(sector), key=lambda p: p.distance(depot)):
            inside = None if zones is None else zones.intersection(polygon)
            obstacles = (None if inside is None or inside.is_empty else
                         inside if inside.geom_type in ("Polygon", "MultiPolygon") else
                         shapely.MultiPolygon([g for g in shapely.get_parts(inside)
                                               if g.geom_type == "Polygon"]))
            # CGAL's decomposition crashes (SIGSEGV) on the Voronoi cells' edges
            # that are nearly parallel to an axis: it works on the map turned by
            # TURN radians, and the lanes are turned back
            turned = orient(rotate(polygon, TURN, origin=(0, 0), use_radians=True), 1.0)
            if obstacles is not None:
                obstacles = rotate(obstacles, TURN, origin=(0, 0), use_radians=True)
            for piece in sorted(decompose_polygon(turned, obstacles),
                                key=lambda p: p.distance(rotate(depot, TURN, origin=(0, 0),
                                                                use_radians=True))):
                try:
                    lines = generate_sweep_pattern(piece, 1.5 * radius, connect_sweeps=True)
                except ValueError:  # a sliver
                    continue
                for line in lines:
                    path.extend(rotate(line, -TURN, origin=(0, 0), use_radians=True).coords)
        mine = np.flatnonzero((owner == u) & s.reachable[u])
        rounds: list[list[int]] = [[] for _ in range(s.rounds)]
        if len(path) >= 2 and len(mine):
            line = shapely.LineString(path)
            order = mine[np.argsort(shapely.line_locate_point(line, shapely.points(xy[mine])),
                                    kind="stable")]
            _cut(s, u, order, rounds)
        tours.append(rounds)
    seconds = time.perf_counter() - started
    ids = [[[s.targets[i].id for i in f] for f in r] for r in tours]
    return {**_metrics(scenario, ids, None), "s": seconds}


def _case(name: str, tmp: Path, limit: float, *, calm: bool = False, zones: bool = True,
          peers: bool = True) -> dict:
    geo, conf = write(name, tmp, calm=calm, zones=zones)
    scenario, plan = geo.with_suffix(".json"), geo.with_suffix(".plan.json")
    row: dict = {"map": geo.stem}
    try:
        row["convert"] = _earlybird("convert", "--from", "geojson", str(geo), "--settings",
                                    str(conf), "-o", str(scenario))[:2]
        row["plan"] = _earlybird("plan", str(scenario), "--time-limit", str(limit), "-o",
                                 str(plan))[:2]
    except RuntimeError as err:
        said = [line for line in str(err).splitlines() if "earlybird: error:" in line]
        text = said[-1] if said else str(err).splitlines()[-1]
        row["refused"] = text[text.find("earlybird: error:"):][:400]
        return row
    row["check"] = _earlybird("check", str(scenario), str(plan))[:2]
    row["earlybird"] = _metrics(scenario, None, plan)
    if zones and name == "flood-10km":
        missions = tmp / f"{geo.stem}-qgc"
        row["export"] = _earlybird("export", str(scenario), str(plan), "--format", "qgc",
                                   "-o", str(missions))[:2]
        row["avoid"] = _missions_avoid(geo, missions)
        row["replan"] = _replan(scenario, plan, tmp, REPLAN_LIMIT)
    if peers and not zones:
        row["sweep"] = _sector_sweep(scenario, geo.with_suffix(".sweep.json"))
    if peers:
        row["trajgenpy"] = _trajgenpy(scenario)
    print(json.dumps(row), flush=True)
    return row


REPLAN_LIMIT = 120.0
"""``replan --time-limit`` of the zoned 10 km map after round 1."""


def _replan(scenario: Path, plan: Path, tmp: Path, limit: float) -> dict:
    """``replan`` after round 1 (the first drone lost, a new wind from the
    south-west) as a whole process, and ``check`` of its plan."""
    data = json.loads(scenario.read_text())
    events = {"format": "earlybird.events/1", "after_round": 1, "events": [
        {"type": "drone_lost", "drone": data["drones"][0]["id"]},
        {"type": "wind", "wind": {"speed_mps": 7.0, "from_deg": 230.0}}]}
    path = tmp / "events.json"
    path.write_text(json.dumps(events))
    new_plan, new_scenario = tmp / "replanned.plan.json", tmp / "replanned.json"
    run = _earlybird("replan", str(scenario), str(plan), str(path), "-o", str(new_plan),
                     "--scenario-out", str(new_scenario), "--time-limit", str(limit))
    checked = _earlybird("check", str(new_scenario), str(new_plan))
    return {"s": run[0], "mib": run[1], "check_s": checked[0],
            "ok": " OK;" in checked[2] or ": OK" in checked[2]}


def _missions_avoid(geo: Path, folder: Path) -> dict:
    """How near the QGC missions in ``folder`` come to the zones of the map
    ``geo`` (module docstring): missions, segments, segments entering a
    zone, the least distance in metres."""
    import pyproj
    import shapely

    features = json.loads(geo.read_text())["features"]
    zones = [f["geometry"]["coordinates"][0] for f in features
             if f["properties"].get("role") == "no-fly"]
    lon0, lat0 = np.mean(np.vstack([np.asarray(z) for z in zones]), axis=0)
    local = pyproj.Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lon_0={lon0} +lat_0={lat0} +datum=WGS84 +units=m",
        always_xy=True)
    polygons = [shapely.Polygon(np.column_stack(local.transform(*np.asarray(z).T)))
                for z in zones]
    union = shapely.union_all(polygons)
    missions = segments = entering = 0
    least = float("inf")
    for path in sorted(folder.rglob("*.plan")):
        mission = json.loads(path.read_text())["mission"]
        home = mission["plannedHomePosition"]
        lonlat = [(home[1], home[0])]
        for item in mission["items"]:
            if item.get("command") == 16:  # MAV_CMD_NAV_WAYPOINT: params 4, 5 are lat, lon
                lonlat.append((item["params"][5], item["params"][4]))
        lonlat.append((home[1], home[0]))
        xy = np.column_stack(local.transform(*np.asarray(lonlat).T))
        lines = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
        missions += 1
        segments += len(lines)
        entering += int(shapely.intersects(lines, union).sum())
        least = min(least, float(shapely.distance(lines, union).min()))
    return {"missions": missions, "segments": segments, "entering": entering,
            "least_m": least}


def _small(reference: str, tmp: Path, repeats: int) -> list[tuple[str, float, float]]:
    """paper-650's default plan and its replan after round 1, whole processes,
    the current tree and ``reference`` alternately: (what, median now, median then)."""
    with reference_tree(REPO, reference) as ref:
        example = REPO / "examples" / "paper-650.json"
        events = tmp / "events.json"
        first = tmp / "first.json"
        subprocess.run([*EARLYBIRD, "plan", str(example), "-o", str(first)], check=True,
                       capture_output=True)
        plan = json.loads(first.read_text())
        lost = plan["tours"][0]["drone"]
        events.write_text(json.dumps({"format": "earlybird.events/1", "after_round": 1,
                                      "events": [{"type": "drone_lost", "drone": lost}]}))
        jobs = {"paper-650 plan": ["plan", str(example), "-o", str(tmp / "p.json")],
                "paper-650 replan": ["replan", str(example), str(first), str(events), "-o",
                                     str(tmp / "r.json"), "--scenario-out",
                                     str(tmp / "rs.json")]}
        rows = []
        for what, args in jobs.items():
            now, then = [], []
            for src in (REPO / "src", ref / "src"):  # each tree's kernels loaded once
                _earlybird(*args, src=src)
            for _ in range(repeats):
                now.append(_earlybird(*args, src=REPO / "src")[0])
                then.append(_earlybird(*args, src=ref / "src")[0])
            rows.append((what, statistics.median(now), statistics.median(then)))
            print(what, rows[-1], flush=True)
        return rows


def _write(rows: list[dict], small: list[tuple[str, float, float]], reference: str | None,
           out: Path, limits: dict[str, float]) -> None:
    def mib(x: float) -> str:
        return f"{x:.0f}"

    lines = ["# Disaster-sized maps", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_scale.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}. Maps from `benchmarks/scale_maps.py`; "
             "whole processes (wall time, peak memory of the process).", "",
             "| map | targets | convert s / MiB | plan s / MiB (time limit) | MiB per 1,000 "
             "points | check | AC | round with 50 % | covered |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in rows:
        if "refused" in row:
            lines.append(f"| {row['map']} | | refused: {row['refused']} | | | | | | |")
            continue
        e = row["earlybird"]
        (cs, cm), (ps, pm) = row["convert"], row["plan"]
        lines.append(
            f"| {row['map']} | {e['targets']:,} | {cs:.1f} / {mib(cm)} | {ps:.1f} / {mib(pm)} "
            f"({limits[row['map']]:g} s) | {pm / e['targets'] * 1000:.0f} | "
            f"{'OK' if e['ok'] else 'FAILED'} | {e['ac']:.0f} | {e['half']} | "
            f"{e['covered']:,} |")
    lines += ["", "Side by side (every plan checked; AC: accumulative coverage, the "
              "inspection delay's measure, formats.md):", "",
              "| map | earlybird AC | sector sweep AC (ratio) | trajgenpy BCD AC (ratio) | "
              "peers' check |", "| --- | --- | --- | --- | --- |"]
    for row in rows:
        if "refused" in row or row["map"].endswith("-calm"):
            continue
        e = row["earlybird"]
        cells = []
        oks = []
        for peer in ("sweep", "trajgenpy"):
            p = row.get(peer)
            if p is None:
                cells.append("not run" if peer == "sweep" else "not installed")
                continue
            cells.append(f"{p['ac']:.0f} ({e['ac'] / p['ac']:.3f}x) in {p['s']:.1f} s")
            oks.append(f"{peer} {'OK' if p['ok'] else 'FAILED ' + '; '.join(p['problems'])}")
        lines.append(f"| {row['map']} | {e['ac']:.0f} | {cells[0]} | {cells[1]} | "
                     f"{', '.join(oks)} |")
    for row in rows:
        avoid = row.get("avoid")
        if avoid:
            (es, em) = row["export"]
            lines += ["", f"{row['map']}: `export --format qgc` {es:.1f} s / {em:.0f} MiB, "
                      f"{avoid['missions']} missions of {avoid['segments']:,} segments; "
                      f"{avoid['entering']} segments enter a zone, and the nearest any "
                      f"comes to one (as drawn, before its clearance) is "
                      f"{avoid['least_m']:.1f} m."]
        again = row.get("replan")
        if again:
            lines += ["", f"{row['map']}: `replan --time-limit {REPLAN_LIMIT:g}` after round 1 "
                      f"(a drone lost, a new 7 m/s wind) {again['s']:.1f} s / "
                      f"{again['mib']:.0f} MiB, check {'OK' if again['ok'] else 'FAILED'}."]
    calm = {r["map"].replace("-calm", ""): r for r in rows if r["map"].endswith("-calm")
            and "earlybird" in r}
    lines += ["", "The cost of the wind (the same map planned in still air):", ""]
    for row in rows:
        twin = calm.get(row["map"])
        if twin is not None and "earlybird" in row:
            lines.append(f"- {row['map']}: AC {row['earlybird']['ac']:.0f} in the wind, "
                         f"{twin['earlybird']['ac']:.0f} in still air "
                         f"({row['earlybird']['ac'] / twin['earlybird']['ac']:.3f}x).")
    if small:
        lines += ["", f"Small instances, whole processes, the current tree and {reference} "
                  "alternately (medians):", "", "| job | now (s) | " + str(reference) +
                  " (s) | ratio |", "| --- | --- | --- | --- |"]
        lines += [f"| {w} | {a:.2f} | {b:.2f} | {a / b:.3f} |" for w, a, b in small]
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="flood-3km,flood-3km-calm",
                    help="comma-separated: flood-3km, flood-3km-calm, flood-10km, "
                         "flood-10km-nozones")
    ap.add_argument("--reference", help="commit to time the small instances against")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks/results/scale.md")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other maps' rows (and the small instances) of the last "
                         "run (the .json beside --out)")
    a = ap.parse_args()
    limits = {"flood-3km": 60.0, "flood-3km-calm": 60.0, "flood-10km": 300.0,
              "flood-10km-nozones": 300.0}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in filter(None, a.maps.split(",")):  # (--maps "": the small instances only)
            base = name.replace("-calm", "").replace("-nozones", "")
            rows.append(_case(base, Path(tmp), limits[name], calm=name.endswith("-calm"),
                              zones=not name.endswith("-nozones") and base == "flood-10km",
                              peers=not name.endswith("-calm")))
        small = _small(a.reference, Path(tmp), a.repeats) if a.reference else []
    store = a.out.with_suffix(".json")
    reference = a.reference
    if a.merge and store.exists():
        last = json.loads(store.read_text())
        done = {r["map"] for r in rows}
        rows = [r if r["map"] not in done else next(x for x in rows if x["map"] == r["map"])
                for r in last["rows"]] + [r for r in rows
                                          if r["map"] not in {x["map"] for x in last["rows"]}]
        if not small:
            small, reference = [tuple(x) for x in last["small"]], last["reference"]
    store.write_text(json.dumps({"rows": rows, "small": small, "reference": reference},
                                indent=1))
    _write(rows, small, reference, a.out, limits)


if __name__ == "__main__":
    main()
