#!/usr/bin/env python3
"""Terrain (issue 35): plans over a real DEM, whole processes.

The map is the bundled example (``examples/terrain``: a 6 km search over
HydroSHEDS ground near Fort Worth, 88 m of relief, flown 60 m above it,
climbing at 2 units a metre on top of 1 a metre flown), converted from its
GeoJSON and its DEM, and the same scenario with the relief made 5 times
steeper (heights about their mean times 5). For each:

- ``plan`` with the defaults, as a whole process, beside the same scenario
  without its terrain (the flat plan: same map, same drones), alternately,
  ``--runs`` times each: the median wall times and their ratio;
- ``check`` of the terrain plan, and an independent recomputation of its
  energy from the scenario and plan files alone (plain Python below: the
  spec's bilinear ground and sampled climbs, nothing of earlybird's);
- the terrain-blind plan (the flat plan) checked over the terrain: its
  flights over their battery, and its weighted coverage once each such
  flight is trimmed from its end until it fits (the recomputation above
  decides): what a team that ignored the ground could fly at best;
- ``export --format qgc`` of the terrain plan: every waypoint's height
  against the DEM + agl_m, and every segment sampled at the DEM's cell
  size: the least height above the ground it comes to.

Results go to ``benchmarks/results/terrain.md`` and ``terrain.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _measure import run_child  # noqa: E402

REPO = HERE.parent
EXAMPLE = REPO / "examples" / "terrain"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def ground(terrain: dict, x: float, y: float) -> float:
    """formats.md's ground height, written out (NaN outside or by a null)."""
    h, cell = terrain["heights"], terrain["cell_m"]
    fx, fy = (x - terrain["origin"][0]) / cell, (y - terrain["origin"][1]) / cell
    rows, cols = len(h), len(h[0])
    if not (0 <= fx <= cols - 1 and 0 <= fy <= rows - 1):
        return math.nan
    j, i = min(int(math.floor(fx)), cols - 2), min(int(math.floor(fy)), rows - 2)
    tx, ty = fx - j, fy - i
    corners = (h[i][j], h[i][j + 1], h[i + 1][j], h[i + 1][j + 1])
    if any(v is None for v in corners):
        return math.nan
    return ((corners[0] * (1 - tx) + corners[1] * tx) * (1 - ty)
            + (corners[2] * (1 - tx) + corners[3] * tx) * ty)


def flight_energy(scn: dict, drone: dict, stops: list[dict]) -> float:
    """The spec's linear energy of a flight over terrain (straight legs: the
    example has no zone): hover + metres + climbs, take-off and landing."""
    e, t = scn["energy"], scn["terrain"]
    points = [drone["depot"], *[s["xy"] for s in stops], drone["depot"]]
    metres = up = down = 0.0
    for (px, py), (qx, qy) in zip(points[:-1], points[1:], strict=True):
        length = math.hypot(qx - px, qy - py)
        metres += length
        n = math.ceil(length / (t["cell_m"] / 2))
        if n == 0:
            continue
        heights = [ground(t, px + k / n * (qx - px), py + k / n * (qy - py)) for k in range(n + 1)]
        for a, b in zip(heights[:-1], heights[1:], strict=True):
            up += max(b - a, 0.0)
            down += max(a - b, 0.0)
    hover = sum(s.get("hover_s", 0.0) for s in stops)
    return (e.get("hover_cost", 1.0) * hover + e.get("distance_cost", 1.0) * metres
            + e.get("climb_cost", 0.0) * (t["agl_m"] + up)
            + e.get("descent_cost", 0.0) * (t["agl_m"] + down))


def recompute(scn: dict, plan: dict, trim: bool = False) -> dict:
    """Energy of every flight of ``plan`` over ``scn``'s terrain, the flights
    over battery, and (``trim``) the weighted coverage once each is cut
    from its end until it fits."""
    drones = {d["id"]: d for d in scn["drones"]}
    targets = {t["id"]: t for t in scn["targets"]}
    rounds = scn["rounds"]
    weights = [rounds - k for k in range(rounds)]  # ac
    total = 0.0
    over, worst = 0, 0.0
    seen: set[str] = set()
    w = 0.0
    for tour in plan["tours"]:
        drone = drones[tour["drone"]]
        for k, flight in enumerate(tour["rounds"]):
            stops = [targets[i] for i in flight]
            if not stops:
                continue
            energy = flight_energy(scn, drone, stops)
            total += energy
            if energy > drone["battery"] * (1 + 1e-9):
                over += 1
                worst = max(worst, energy / drone["battery"])
                while trim and stops and flight_energy(scn, drone, stops) > drone["battery"]:
                    stops = stops[:-1]
            for s in stops:
                if s["id"] not in seen:
                    seen.add(s["id"])
                    w += weights[k] * s.get("value", 1.0)
    return {"energy_total": total, "over_battery": over, "worst_share": worst,
            "trimmed_w": w}


def steeper(scn: dict, factor: float) -> dict:
    out = json.loads(json.dumps(scn))
    values = [v for row in out["terrain"]["heights"] for v in row if v is not None]
    mean = sum(values) / len(values)
    out["terrain"]["heights"] = [[None if v is None else mean + factor * (v - mean)
                                  for v in row] for row in out["terrain"]["heights"]]
    out["name"] = f"{scn['name']}-x{factor:g}"
    return out


def flat(scn: dict) -> dict:
    out = json.loads(json.dumps(scn))
    out.pop("terrain")
    for key in ("climb_cost", "descent_cost"):
        out["energy"].pop(key, None)
    out["name"] = scn["name"] + "-flat"
    return out


def missions(scn_path: Path, plan_path: Path, scn: dict, folder: Path) -> dict:
    """QGC export of the plan, measured against the scenario's ground."""
    from pyproj import Transformer

    wall, _, _ = run_child([*EARLYBIRD, "export", str(scn_path), str(plan_path), "--format",
                            "qgc", "-o", str(folder)])
    geo = scn["geo"]
    aeqd = (f"+proj=aeqd +lat_0={geo['lat_0']!r} +lon_0={geo['lon_0']!r} +datum=WGS84 "
            "+units=m +no_defs")
    forward = Transformer.from_crs("EPSG:4326", aeqd, always_xy=True)
    t = scn["terrain"]
    agl, cell = t["agl_m"], t["cell_m"]
    off, lowest, waypoints, files = 0.0, math.inf, 0, 0
    for path in sorted(folder.glob("*.plan")):
        files += 1
        items = json.loads(path.read_text())["mission"]["items"]
        flown = [i for i in items if i["command"] in (16, 22)]
        waypoints += len(flown)
        x, y = forward.transform([i["params"][5] for i in flown], [i["params"][4] for i in flown])
        z = [i["params"][6] for i in flown]
        for k in range(len(flown)):
            off = max(off, abs(z[k] - ground(t, x[k], y[k]) - agl))
        for k in range(len(flown) - 1):
            n = max(1, math.ceil(math.hypot(x[k + 1] - x[k], y[k + 1] - y[k]) / cell))
            for s in range(n + 1):
                f = s / n
                above = (z[k] + f * (z[k + 1] - z[k])
                         - ground(t, x[k] + f * (x[k + 1] - x[k]), y[k] + f * (y[k + 1] - y[k])))
                lowest = min(lowest, above)
    return {"export_s": wall, "files": files, "waypoints": waypoints,
            "waypoint_off_m": off, "lowest_above_ground_m": lowest}


def plan(scn_path: Path, out: Path) -> float:
    wall, _, _ = run_child([*EARLYBIRD, "plan", str(scn_path), "-o", str(out)])
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        base = work / "hills.json"
        convert_s, convert_mib, _ = run_child(
            [*EARLYBIRD, "convert", "--from", "geojson", str(EXAMPLE / "hills.geojson"),
             "--settings", str(EXAMPLE / "hills.toml"), "-o", str(base)])
        scn0 = json.loads(base.read_text())
        for factor in (1.0, 5.0):
            scn = scn0 if factor == 1.0 else steeper(scn0, factor)
            name = scn["name"]
            path = work / f"{name}.json"
            path.write_text(json.dumps(scn))
            flat_path = work / f"{name}-flat.json"
            flat_path.write_text(json.dumps(flat(scn)))
            times: dict[str, list[float]] = {"terrain": [], "flat": []}
            for _ in range(args.runs):
                times["terrain"].append(plan(path, work / f"{name}-plan.json"))
                times["flat"].append(plan(flat_path, work / f"{name}-flat-plan.json"))
            terrain_plan = json.loads((work / f"{name}-plan.json").read_text())
            flat_plan = json.loads((work / f"{name}-flat-plan.json").read_text())
            check = subprocess.run([*EARLYBIRD, "check", str(path),
                                    str(work / f"{name}-plan.json")],
                                   capture_output=True, text=True)
            blind = subprocess.run([*EARLYBIRD, "check", str(path),
                                    str(work / f"{name}-flat-plan.json")],
                                   capture_output=True, text=True)
            mine = recompute(scn, terrain_plan)
            theirs = recompute(scn, flat_plan, trim=True)
            relief = max(v for r in scn["terrain"]["heights"] for v in r if v is not None) - min(
                v for r in scn["terrain"]["heights"] for v in r if v is not None)
            row = {
                "scenario": name, "targets": len(scn["targets"]), "relief_m": relief,
                "plan_s": statistics.median(times["terrain"]),
                "flat_plan_s": statistics.median(times["flat"]),
                "check": check.returncode == 0,
                "w": terrain_plan["metrics"]["weighted_coverage"],
                "ac": terrain_plan["metrics"]["accumulative_coverage"],
                "energy_reported": terrain_plan["metrics"]["energy_total"],
                "energy_recomputed": mine["energy_total"],
                "over_battery_recomputed": mine["over_battery"],
                "blind_check_ok": blind.returncode == 0,
                "blind_over_battery": theirs["over_battery"],
                "blind_worst_share": theirs["worst_share"],
                "blind_w": flat_plan["metrics"]["weighted_coverage"],
                "blind_trimmed_w": theirs["trimmed_w"],
                **missions(path, work / f"{name}-plan.json", scn, work / f"{name}-qgc"),
            }
            row["ratio"] = row["plan_s"] / row["flat_plan_s"]
            rows.append(row)
            print(json.dumps(row), flush=True)
    out = {"machine": platform.platform(), "python": platform.python_version(),
           "convert_s": convert_s, "convert_mib": convert_mib, "runs": args.runs, "rows": rows}
    (HERE / "results" / "terrain.json").write_text(json.dumps(out, indent=1) + "\n")
    lines = ["# Terrain (issue 35)", "",
             "`python benchmarks/bench_terrain.py` (see its docstring). The bundled example "
             "`examples/terrain` (a real DEM) and the same relief x5; whole processes, "
             f"median of {args.runs} alternating runs. Convert (GeoJSON + DEM): "
             f"{convert_s:.2f} s, {convert_mib:.0f} MiB.", "",
             "| scenario | targets | relief m | plan s | flat plan s | ratio | check | W | "
             "energy reported / recomputed | blind: flights over / worst | blind W / trimmed |"
             " QGC waypoints | waypoint off m | lowest above ground m |",
             "|" + "---|" * 14]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['targets']} | {r['relief_m']:.0f} | {r['plan_s']:.2f} | "
            f"{r['flat_plan_s']:.2f} | {r['ratio']:.2f} | {'OK' if r['check'] else 'FAIL'} | "
            f"{r['w']:.4f} | {r['energy_reported']:.1f} / {r['energy_recomputed']:.1f} | "
            f"{r['blind_over_battery']} / {100 * r['blind_worst_share']:.1f} % | "
            f"{r['blind_w']:.4f} / {r['blind_trimmed_w']:.4f} | {r['waypoints']} | "
            f"{r['waypoint_off_m']:.2e} | {r['lowest_above_ground_m']:.2f} |")
    lines += ["", f"Machine: {out['machine']}, Python {out['python']}."]
    (HERE / "results" / "terrain.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
