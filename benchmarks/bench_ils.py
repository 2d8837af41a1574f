#!/usr/bin/env python3
"""The ``ils`` solver beside the VRP baseline and AC-GaP (issue: routing-grade planner).

1. Two families, 5 seeds each, same scenarios and machine, one run:
   ``paper`` preset with 650 targets, and the tight family (1000 targets,
   3000 m square, battery 3600, depots below the square). Planners:
   ``earlybird plan -a ils`` (defaults), AC-GaP, and
   ``shared/peers/pyvrp_rounds.py`` at 5 s and 1 s per round. Per seed: new
   per round, AC, delay in rounds and seconds, energy, whole-process wall,
   the checker's verdict; then means and ratios. Target: ils AC >= the 5 s
   baseline's mean AC in <= 1/5 of its wall time.
2. 5,000 targets, 20 drones, N = 20: wall time and peak RSS (target 60 s).
3. Team Orienteering set 7 (Chao et al. 1996): every instance with
   ``-a ils --restarts 6 --iterations 100000 --energy-price 0.5`` (target:
   >= Chao's 1996 score within 10 s each), beside PyVRP at 5 s.

The numba kernels are compiled (and cached) by a warm-up run first, as after
installation; the timed runs load them from the cache.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
PEER = SHARED / "peers" / "pyvrp_rounds.py"
TOP = SHARED / "benchmarks" / "top-set7"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]
# one-round plans: recombination of the restarts' flights is on by default
TOP_ARGS = ["--restarts", "12", "--iterations", "50000", "--energy-price", "0.5"]
"""The tuned settings of ``ils-top-tuned.md``; ``--top-args`` replaces them (for
example ``--top-args='--time-limit 10'``: the defaults, given a time limit)."""
FAMILIES = {
    "paper-650": ["--preset", "paper", "--targets", "650"],
    "tight-1000": ["--preset", "paper", "--targets", "1000", "--side-m", "3000",
                   "--battery", "3600"],
}


def check(scenario: Path, plan: Path) -> str:
    proc = subprocess.run([*EARLYBIRD, "check", str(scenario), str(plan)],
                          capture_output=True, text=True)
    return "OK" if proc.returncode == 0 else "FAILED"


def run_planner(tmp: Path, scenario: Path, planner: str, seed: int) -> tuple[float, float, dict]:
    out = tmp / f"{scenario.stem}-{planner}.json"
    if planner == "ils":
        cmd = [*EARLYBIRD, "plan", str(scenario), "-a", "ils", "--seed", str(seed), "-o", str(out)]
    elif planner == "ac-gap":
        cmd = [*EARLYBIRD, "plan", str(scenario), "-a", "gap", "-o", str(out)]
    else:
        per_round = planner.removeprefix("pyvrp-").removesuffix("s")
        cmd = [sys.executable, str(PEER), str(scenario), "--time-per-round", per_round,
               "--seed", str(seed), "-o", str(out)]
    wall, rss, _ = run_child(cmd)
    data = json.loads(out.read_text())
    data["_check"] = check(scenario, out)
    return wall, rss, data


def families(tmp: Path, seeds: int, lines: list[str]) -> None:
    planners = ["ils", "ac-gap", "pyvrp-5s", "pyvrp-1s"]
    for family, gen_args in FAMILIES.items():
        lines += [f"## {family}", "",
                  "| seed | planner | new per round | AC | delay (rounds) | delay (s) | energy "
                  "| wall (s) | check |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        results: dict[str, list[tuple[float, float]]] = {p: [] for p in planners}
        for seed in range(1, seeds + 1):
            scn = tmp / f"{family}-{seed}.json"
            subprocess.run([*EARLYBIRD, "generate", *gen_args, "--seed", str(seed), "-o",
                            str(scn)], check=True, stdout=subprocess.DEVNULL)
            for planner in planners:
                wall, _, data = run_planner(tmp, scn, planner, seed)
                m = data["metrics"]
                results[planner].append((m["accumulative_coverage"], wall))
                row = (f"| {seed} | {planner} | {m['new_per_round']} | "
                       f"{m['accumulative_coverage']} | {m['avg_delay_rounds']:.3f} | "
                       f"{m['avg_delay_s']:.0f} | {m['energy_total']:.0f} | {wall:.2f} | "
                       f"{data['_check']} |")
                lines.append(row)
                print(family, row, flush=True)
        base_ac = np.mean([ac for ac, _ in results["pyvrp-5s"]])
        base_wall = np.mean([w for _, w in results["pyvrp-5s"]])
        lines += ["", "| planner | mean AC | mean wall (s) | AC / 5 s baseline | "
                  "wall / 5 s baseline |", "| --- | --- | --- | --- | --- |"]
        for planner in planners:
            ac = np.mean([a for a, _ in results[planner]])
            wall = np.mean([w for _, w in results[planner]])
            lines.append(f"| {planner} | {ac:.1f} | {wall:.2f} | {ac / base_ac:.4f} | "
                         f"{wall / base_wall:.3f} |")
        lines.append("")


def scale(tmp: Path, lines: list[str]) -> None:
    scn = tmp / "big.json"
    subprocess.run([*EARLYBIRD, "generate", "--preset", "paper", "--targets", "5000",
                    "--drones", "20", "--seed", "1", "-o", str(scn)], check=True,
                   stdout=subprocess.DEVNULL)
    lines += ["## 5,000 targets, 20 drones, N = 20 (target: <= 60 s)", "",
              "| planner | wall (s) | peak RSS (MiB) | new per round | AC | check |",
              "| --- | --- | --- | --- | --- | --- |"]
    for planner in ("ils", "ac-gap"):
        wall, rss, data = run_planner(tmp, scn, planner, 1)
        m = data["metrics"]
        lines.append(f"| {planner} | {wall:.2f} | {rss:.0f} | {m['new_per_round']} | "
                     f"{m['accumulative_coverage']} | {data['_check']} |")
        print(lines[-1], flush=True)
    lines.append("")


def top(tmp: Path, lines: list[str], with_baseline: bool,
        top_args: list[str] = TOP_ARGS) -> None:
    reference = {r["instance"]: int(r["chao1996_score"])
                 for r in csv.DictReader((TOP / "chao1996.csv").open())}
    lines += ["## Team Orienteering set 7 (Chao, Golden and Wasil 1996)", "",
              f"`earlybird convert --from top`, then `plan -a ils {' '.join(top_args)}`; "
              "PyVRP at 5 s on the same scenario.", "",
              "| instance | Chao 1996 | ils | ils wall (s) | PyVRP 5 s | ils >= Chao |",
              "| --- | --- | --- | --- | --- | --- |"]
    reached, worst = 0, 0.0
    for name in sorted(reference):
        scn = tmp / f"{name}.json"
        subprocess.run([*EARLYBIRD, "convert", "--from", "top", str(TOP / f"{name}.txt"), "-o",
                        str(scn)], check=True, stdout=subprocess.DEVNULL)
        out = tmp / f"{name}-ils.json"
        wall, _, _ = run_child([*EARLYBIRD, "plan", str(scn), "-a", "ils", *top_args, "-o",
                                str(out)])
        score = json.loads(out.read_text())["metrics"]["weighted_coverage"]
        assert check(scn, out) == "OK"
        vrp = ""
        if with_baseline:
            _, _, data = run_planner(tmp, scn, "pyvrp-5s", 1)
            vrp = f"{data['metrics']['weighted_coverage']:.0f}"
        ok = score >= reference[name]
        reached += ok
        worst = max(worst, wall)
        lines.append(f"| {name} | {reference[name]} | {score:.0f} | {wall:.2f} | {vrp} | "
                     f"{'yes' if ok else 'no'} |")
        print(lines[-1], flush=True)
    lines += ["", f"ils reaches Chao's 1996 score on {reached} of {len(reference)} instances; "
              f"slowest instance {worst:.1f} s.", ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "ils.md"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--parts", default="families,scale,top")
    ap.add_argument("--no-top-baseline", action="store_true")
    ap.add_argument("--top-args", default=" ".join(TOP_ARGS),
                    help="ils options for the TOP part (default: the tuned settings)")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    lines = [
        "# ils beside the VRP baseline",
        "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_ils.py` on {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}. Whole-process wall times; plans checked by "
        "`earlybird check`.",
        "",
    ]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        warm = tmp / "warm.json"
        subprocess.run([*EARLYBIRD, "generate", "--targets", "30", "-o", str(warm)], check=True,
                       stdout=subprocess.DEVNULL)
        subprocess.run([*EARLYBIRD, "plan", str(warm), "-a", "ils", "-o", str(tmp / "w.json")],
                       check=True, stdout=subprocess.DEVNULL)
        if "families" in parts:
            families(tmp, args.seeds, lines)
        if "scale" in parts:
            scale(tmp, lines)
        if "top" in parts:
            top(tmp, lines, not args.no_top_baseline, args.top_args.split())
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
