#!/usr/bin/env python3
"""Search areas (issue 25): points, coverage, planning, and the lane sweep.

A 2 km x 2 km area (value 100) at a 40 m footprint, 5 drones on its south
edge flying 8 m/s with 30-minute batteries (linear energy: 1 per metre, 8
per hover second; no hover at the points), N = 10 rounds:

1. ``earlybird areas`` as a whole process (target <= 3 s): points, their
   ratio to the ideal lattice count (target <= 1.3), the discs' coverage of
   the area (target >= 99.5 %);
2. the default ``plan`` as a whole process (target <= 60 s), checked;
3. the anchor survey tools give: a lane sweep split over flights by battery
   (the points in lane order, each drone in turn taking the next points
   while the flight still returns within its battery, round after round),
   checked the same way. For both: the round in which 50 % and 100 % of the
   area's value is seen, accumulative coverage, and the metres flown per
   point (how close the flights come to the lanes' own spacing).

Results go to ``benchmarks/results/areas.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def scenario(side: float = 2000.0, footprint: float = 40.0) -> dict:
    battery = 30 * 60 * 8.0  # metres at 8 m/s in 30 minutes
    drones = [{"id": f"u{k + 1}", "depot": [side * (k + 0.5) / 5, -50.0], "battery": battery,
               "speed_mps": 8.0} for k in range(5)]
    return {"format": "earlybird.scenario/1", "name": "area-2km", "rounds": 10,
            "weights": "ac", "energy": {"model": "linear", "hover_cost": 8.0,
                                        "distance_cost": 1.0},
            "drones": drones, "targets": [],
            "areas": [{"id": "block", "polygon": [[0, 0], [side, 0], [side, side], [0, side]],
                       "value": 100.0, "footprint_m": footprint}]}


def lane_sweep(s) -> list[list[list[int]]]:
    """The survey tool's plan: points in lane order, cut by battery, drones in turn."""
    from earlybird.model.metrics import flight_stats

    order = [i for i, t in enumerate(s.targets) if t.area is not None]
    tours: list[list[list[int]]] = [[] for _ in s.drones]
    k = 0
    for _ in range(s.rounds):
        for u, drone in enumerate(s.drones):
            flight: list[int] = []
            while k < len(order):
                trial = flight + [order[k]]
                if flight_stats(s, u, trial).energy > drone.battery:
                    break
                flight, k = trial, k + 1
            tours[u].append(flight)
    return tours


def levels(s, tours) -> dict[str, object]:
    from earlybird.model.metrics import compute_metrics, inspection_rounds

    tau = inspection_rounds(s, tours)
    values = s.values
    total = values.sum()
    seen = [float(values[tau <= n].sum()) / total for n in range(1, s.rounds + 1)]

    def first(share: float) -> str:
        hit = [n + 1 for n, v in enumerate(seen) if v >= share - 1e-9]
        return str(hit[0]) if hit else f"> {s.rounds}"

    m = compute_metrics(s, tours)
    return {"50": first(0.5), "100": first(1.0), "ac": m.accumulative_coverage,
            "w": m.weighted_coverage, "seen": seen}


def per_point(s, tours) -> float:
    """Metres flown per point inspected, over all flights (transit included)."""
    from earlybird.model.metrics import flight_stats

    metres = points = 0.0
    for u, rounds in enumerate(tours):
        for flight in rounds:
            if flight:
                metres += flight_stats(s, u, flight).distance_m
                points += len(flight)
    return metres / points if points else float("nan")


def main() -> None:
    from earlybird.check import check_plan
    from earlybird.io.formats import plan_from_dict, read_plan_dict, read_scenario
    from earlybird.model.plan import Plan

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/areas.md"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        raw, points = tmp / "area.json", tmp / "points.json"
        raw.write_text(json.dumps(scenario()))
        wall_areas, _, out = run_child([*EARLYBIRD, "areas", str(raw), "-o", str(points)])
        line = next(x for x in out.splitlines() if x.startswith("area "))
        print(line, flush=True)
        plan = tmp / "plan.json"
        wall_plan, rss, _ = run_child([*EARLYBIRD, "plan", str(points), "-o", str(plan)])
        s = read_scenario(points)
        ours = plan_from_dict(read_plan_dict(plan), s, str(plan))
        ok = check_plan(s, ours).ok
        sweep = lane_sweep(s)
        sweep_ok = check_plan(s, Plan.from_tours(s, sweep, "lane-sweep")).ok
        a, b = levels(s, ours.tours), levels(s, sweep)
        from earlybird.operations.areas import coverage

        cover = coverage(s, "block")
    lines = [
        "# Search areas", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_areas.py` on {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}. A 2 km x 2 km area (value 100), 40 m "
        "footprint, 5 drones at 8 m/s with 30-minute batteries, N = 10; whole processes.", "",
        f"- `earlybird areas`: {wall_areas:.2f} s (target <= 3 s): {line.split(': ', 1)[1]}; "
        f"coverage recomputed {100 * cover:.2f} % (target >= 99.5 %).",
        f"- default `plan`: {wall_plan:.1f} s (target <= 60 s), {rss:.0f} MiB, "
        f"check {'OK' if ok else 'FAILED'}.", "",
        "| plan | check | round with 50 % of the value | round with 100 % | AC | W(N) | "
        "metres flown per point |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        f"| earlybird (default ils) | {'OK' if ok else 'FAILED'} | {a['50']} | {a['100']} | "
        f"{a['ac']} | {a['w']:.1f} | {per_point(s, ours.tours):.1f} |",
        f"| lane sweep cut by battery | {'OK' if sweep_ok else 'FAILED'} | {b['50']} | "
        f"{b['100']} | {b['ac']} | {b['w']:.1f} | {per_point(s, sweep):.1f} |", "",
        f"The lattice's points are {3 ** 0.5 * 20:.1f} m apart along a lane: a flight's "
        "metres per point above that are its transit to and from the depot and its turns.",
        "",
        "Share of the value seen by the end of each round (earlybird / lane sweep): "
        + ", ".join(f"{100 * x:.0f}/{100 * y:.0f}" for x, y in zip(a["seen"], b["seen"],
                                                                    strict=True)), ""]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
