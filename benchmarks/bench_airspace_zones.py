#!/usr/bin/env python3
"""Many no-fly zones: building the obstacle-aware leg matrix (issue 24, item 21).

``generate --no-fly Z`` (paper preset, 650 targets) for Z in 20, 100, 250,
500: the all-pairs leg matrix built in process as shipped (ring edges in
runs of 16, each run with its own bounding box) and, in the same run, with
whole rings as before (one box per ring: a merged outline of hundreds of
edges then costs every segment near it all its edges). The two matrices
are asserted identical. Results go to
``benchmarks/results/airspace-zones.md``.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from earlybird.model import distances
from earlybird.model.generate import generate_scenario

REPO = Path(__file__).resolve().parents[1]


def build(zones: int, run: int) -> tuple[float, np.ndarray, int, int]:
    scenario = generate_scenario("paper", seed=1, no_fly=zones)
    distances._EDGE_RUN = run
    legs = scenario.legs
    started = time.perf_counter()
    matrix = np.array(legs.matrix)
    return time.perf_counter() - started, matrix, len(legs.corners), len(scenario.airspace.no_fly)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--zones", default="20,100,250,500")
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/airspace-zones.md"))
    args = parser.parse_args()
    shipped = distances._EDGE_RUN
    build(5, shipped)  # imports and first calls (shapely, scipy) out of the timings
    rows = []
    for zones in (int(z) for z in args.zones.split(",")):
        new_s, new, corners, _ = build(zones, shipped)
        old_s, old, _, _ = build(zones, 10**9)
        assert np.array_equal(new, old), zones
        rows.append((zones, corners, new_s, old_s))
        print(f"{zones} zones: {corners} corners, {new_s:.2f} s shipped, {old_s:.2f} s whole "
              f"rings", flush=True)
    distances._EDGE_RUN = shipped
    lines = [
        "# Many no-fly zones: the leg matrix", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_airspace_zones.py` on {platform.machine()}, 2 cores, Python "
        f"{platform.python_version()}. `paper` preset, 650 targets, seed 1; the matrix of "
        "every pair of stops, in process; both ways in the same run, matrices identical.", "",
        "| zones | corners | edge runs of 16 (s) | whole rings (s) | ratio |",
        "| --- | --- | --- | --- | --- |",
        *(f"| {z} | {c} | {n:.2f} | {o:.2f} | {n / o:.3f} |" for z, c, n, o in rows), ""]
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
