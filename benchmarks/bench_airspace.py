#!/usr/bin/env python3
"""Restricted airspace: the cost of obstacle-aware leg lengths (issue #11).

1. ``paper`` preset, 650 targets, 25 no-fly zones (``generate --no-fly 25``):
   all-pairs leg lengths in process (target <= 3 s) and their memory; the
   visibility test as shipped (numpy pre-test, shapely for the unsure)
   against shapely alone on the same segments; the default ``plan`` whole
   process beside the same seed without zones (target <= 3x), peak RSS.
2. 5,000 targets x 20 drones, 25 zones: default ``plan`` whole process
   (target <= 90 s, <= 4 GiB).
3. Beside the peer: ``shared/peers/pyvrp_rounds.py`` fed the same
   obstacle-aware leg lengths through ``--matrix``, AC and wall time.

Every plan is checked by ``earlybird check``. Results go to
``benchmarks/results/airspace.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PEER = REPO.parent / "shared" / "peers" / "pyvrp_rounds.py"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def generate(tmp: Path, name: str, args: list[str]) -> Path:
    path = tmp / f"{name}.json"
    subprocess.run([*EARLYBIRD, "generate", *args, "-o", str(path)], check=True,
                   capture_output=True)
    return path


def plan(scenario: Path, out: Path, args: list[str] = ()) -> tuple[float, float, dict]:
    wall, rss, _ = run_child([*EARLYBIRD, "plan", str(scenario), "-o", str(out), *args])
    ok = subprocess.run([*EARLYBIRD, "check", str(scenario), str(out)],
                        capture_output=True).returncode == 0
    data = json.loads(out.read_text())
    data["_check"] = "OK" if ok else "FAILED"
    return wall, rss, data


def legs_in_process(scenario: Path) -> dict[str, float]:
    """Leg-length time and memory, and the visibility test against shapely alone."""
    import shapely

    from earlybird.io.formats import read_scenario

    read_scenario(scenario).legs.path(0, 1)  # imports (shapely, scipy) out of the timing
    s = read_scenario(scenario)
    started = time.perf_counter()
    matrix = s.legs.matrix
    seconds = time.perf_counter() - started
    tracemalloc.start()  # memory on a second copy: tracemalloc slows the first down
    read_scenario(scenario).legs.matrix  # noqa: B018
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    legs = s.legs
    n = len(legs.points)
    ia, ib = np.triu_indices(n, 1)
    p, q = legs.points[ia], legs.points[ib]
    started = time.perf_counter()
    ours = legs.visible(p, q)
    shipped = time.perf_counter() - started
    started = time.perf_counter()
    lines = shapely.linestrings(np.stack([p, q], axis=1))
    alone = shapely.covers(legs._free, lines)
    shapely_s = time.perf_counter() - started
    assert np.array_equal(ours, alone), "the visibility pre-test disagrees with shapely"
    return {"legs_s": seconds, "legs_mib": peak, "corners": len(legs.corners),
            "pairs": len(ia), "blocked": float((~ours).mean()), "visible_s": shipped,
            "shapely_s": shapely_s, "finite": float(np.isfinite(matrix).mean())}


def peer_matrix(scenario: Path, out: Path) -> None:
    """Our leg lengths in the peer's order: depots first, then targets."""
    from earlybird.io.formats import read_scenario

    s = read_scenario(scenario)
    order = np.concatenate([s.num_targets + np.arange(s.num_drones),
                            np.arange(s.num_targets)])
    m = np.array(s.legs.rows(order, order))
    finite = np.isfinite(m)
    m[~finite] = 1e9  # the peer needs numbers: a leg longer than any battery
    np.save(out, m)


def peer(scenario: Path, matrix: Path, out: Path, per_round: str, seed: int
         ) -> tuple[float, float, dict]:
    wall, rss, _ = run_child([sys.executable, str(PEER), str(scenario), "--time-per-round",
                              per_round, "--seed", str(seed), "--matrix", str(matrix),
                              "-o", str(out)])
    ok = subprocess.run([*EARLYBIRD, "check", str(scenario), str(out)],
                        capture_output=True).returncode == 0
    data = json.loads(out.read_text())
    data["_check"] = "OK" if ok else "FAILED"
    return wall, rss, data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "airspace.md"))
    args = ap.parse_args()
    lines = ["# Restricted airspace", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_airspace.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}. Whole-process wall times and peak RSS of "
             "child processes; every plan checked by `earlybird check`.", ""]
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        lines += ["## Leg lengths, paper preset, 650 targets, 25 zones", "",
                  "In process, after the imports. `visible` is the shipped test (numpy "
                  "decides clear and properly crossing segments, shapely the rest) on every "
                  "pair of stops; `shapely alone` is GEOS `covers` on the same segments "
                  "(the results are asserted equal).", "",
                  "| seed | corners | stop pairs | blocked | all legs (s) | legs memory (MiB) "
                  "| visible (s) | shapely alone (s) |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        zoned = {}
        for seed in range(1, args.seeds + 1):
            zoned[seed] = generate(tmp, f"z{seed}", ["--no-fly", "25", "--seed", str(seed)])
            r = legs_in_process(zoned[seed])
            lines.append(f"| {seed} | {r['corners']} | {r['pairs']} | {100 * r['blocked']:.1f} % "
                         f"| {r['legs_s']:.2f} | {r['legs_mib']:.0f} | {r['visible_s']:.2f} | "
                         f"{r['shapely_s']:.2f} |")
            print(lines[-1], flush=True)
        lines += ["", "## Default plan, with and without zones (same seed)", "",
                  "| seed | zones | AC | wall (s) | peak RSS (MiB) | ratio to no zones | check |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for seed in range(1, args.seeds + 1):
            plain = generate(tmp, f"p{seed}", ["--seed", str(seed)])
            w0, m0, d0 = plan(plain, tmp / f"pp{seed}.json")
            w1, m1, d1 = plan(zoned[seed], tmp / f"zp{seed}.json")
            lines.append(f"| {seed} | 0 | {d0['metrics']['accumulative_coverage']} | {w0:.2f} | "
                         f"{m0:.0f} | 1.00 | {d0['_check']} |")
            lines.append(f"| {seed} | 25 | {d1['metrics']['accumulative_coverage']} | {w1:.2f} "
                         f"| {m1:.0f} | {w1 / w0:.2f} | {d1['_check']} |")
            print(lines[-2], lines[-1], sep="\n", flush=True)
        if not args.no_peer:
            lines += ["", "## Beside the peer, the same obstacle-aware leg lengths", "",
                      "`pyvrp_rounds.py --matrix` (our leg lengths, depots first), 5 s and "
                      "1 s per round, against the default `plan` (no time limit).", "",
                      "| seed | planner | new per round | AC | delay (s) | wall (s) | check |",
                      "| --- | --- | --- | --- | --- | --- | --- |"]
            for seed in range(1, args.seeds + 1):
                matrix = tmp / f"m{seed}.npy"
                peer_matrix(zoned[seed], matrix)
                rows = [("ils", *plan(zoned[seed], tmp / f"zq{seed}.json"))]
                for per_round in ("5", "1"):
                    rows.append((f"pyvrp-{per_round}s", *peer(
                        zoned[seed], matrix, tmp / f"v{seed}-{per_round}.json", per_round,
                        seed)))
                for label, wall, _, data in rows:
                    m = data["metrics"]
                    lines.append(f"| {seed} | {label} | {m['new_per_round'][:6]} | "
                                 f"{m['accumulative_coverage']} | {m['avg_delay_s']:.0f} | "
                                 f"{wall:.1f} | {data['_check']} |")
                    print(lines[-1], flush=True)
        lines += ["", "## 5,000 targets x 20 drones, 25 zones", "",
                  "| targets | drones | zones | AC | covered | wall (s) | peak RSS (MiB) | "
                  "check |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        big = generate(tmp, "big", ["--targets", "5000", "--drones", "20", "--no-fly", "25",
                                    "--seed", "1"])
        wall, rss, data = plan(big, tmp / "bigp.json")
        m = data["metrics"]
        lines.append(f"| 5000 | 20 | 25 | {m['accumulative_coverage']} | "
                     f"{m['total_coverage']} | {wall:.1f} | {rss:.0f} | {data['_check']} |")
        print(lines[-1], flush=True)
    lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
