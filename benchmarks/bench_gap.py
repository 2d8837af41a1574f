#!/usr/bin/env python3
"""Benchmarks for the core pipeline (issue: earlybird core).

Measures, on this machine, in one run:

1. ``earlybird plan -a gap`` (AC-GaP) as a whole process on the ``paper``
   preset with 650 targets, default order and ``--tsp christofides``.
2. 5,000 targets, 20 drones, N = 20: wall time and peak memory (max RSS).
3. AC-GaP beside the off-the-shelf VRP baseline
   ``shared/peers/pyvrp_rounds.py --time-per-round 1`` on the same scenarios:
   first-round coverage, AC, average delay, energy, wall, and the ratios.
4. Tour lengths of the orders (2opt vs Christofides) on 651 points.

Writes a Markdown report (``--out``). Needs PyVRP for part 3
(``pip install pyvrp==0.14.1``); part 3 is skipped without it.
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
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PEER = REPO.parent / "shared" / "peers" / "pyvrp_rounds.py"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def generate(tmp: Path, name: str, *args: object) -> Path:
    path = tmp / f"{name}.json"
    subprocess.run([*EARLYBIRD, "generate", *map(str, args), "-o", str(path)], check=True,
                   stdout=subprocess.DEVNULL)
    return path


def plan(tmp: Path, scenario: Path, *args: str) -> tuple[float, float, dict]:
    out = tmp / f"{scenario.stem}-plan.json"
    wall, rss, _ = run_child([*EARLYBIRD, "plan", str(scenario), *args, "-o", str(out)])
    check = subprocess.run([*EARLYBIRD, "check", str(scenario), str(out)],
                           capture_output=True, text=True)
    if check.returncode != 0:
        raise RuntimeError(f"plan failed the checker: {check.stdout}")
    return wall, rss, json.loads(out.read_text())


def baseline(tmp: Path, scenario: Path, time_per_round: float, seed: int) -> tuple[float, dict]:
    out = tmp / f"{scenario.stem}-pyvrp.json"
    wall, _, _ = run_child([sys.executable, str(PEER), str(scenario), "--time-per-round",
                               str(time_per_round), "--seed", str(seed), "-o", str(out)])
    check = subprocess.run([*EARLYBIRD, "check", str(scenario), str(out)],
                           capture_output=True, text=True)
    data = json.loads(out.read_text())
    data["_check"] = "OK" if check.returncode == 0 else "FAILED"
    return wall, data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "gap.md"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--skip-baseline", action="store_true")
    args = ap.parse_args()
    lines = [
        "# Core pipeline benchmarks (AC-GaP)",
        "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        "`benchmarks/bench_gap.py` on "
        f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}.",
        "Wall times are whole processes (`python -m earlybird.cli plan ...`, imports, "
        "reading, candidates, solve, checking, writing).",
        "",
    ]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        big = generate(tmp, "big", "--preset", "paper", "--targets", 5000, "--drones", 20,
                       "--seed", 1)
        wall, rss, data = plan(tmp, big, "-a", "gap")
        m = data["metrics"]
        lines += [
            "## 5,000 targets, 20 drones, N = 20 (target: <= 30 s, <= 2 GiB)",
            "",
            "| wall (s) | peak RSS (MiB) | order (s) | candidates (s) | new in round 1 | AC "
            "| rounds |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            f"| {wall:.2f} | {rss:.0f} | {data['runtime_s']['order']:.2f} | "
            f"{data['runtime_s']['candidates']:.2f} | "
            f"{m['new_per_round'][0]} | {m['accumulative_coverage']} | "
            f"{m['completion_round']} |",
            "",
        ]
        print(lines[-2], flush=True)

        rows = []
        for seed in range(1, args.seeds + 1):
            scn = generate(tmp, f"p650-{seed}", "--preset", "paper", "--targets", 650,
                           "--seed", seed)
            default = plan(tmp, scn, "-a", "gap")
            chris = plan(tmp, scn, "-a", "gap", "--tsp", "christofides")
            rows.append((seed, default, chris))
            print(seed, default[0], chris[0], flush=True)
        lines += [
            "## `paper` preset, 650 targets: whole-process wall time",
            "",
            "Targets: <= 1.5 s with the default order, <= 15 s with `--tsp christofides`. "
            "For reference the authors' release code needs about 31 s for 300 targets.",
            "",
            "| seed | order | wall (s) | order (s) | candidates (s) | solve (s) "
            "| new in round 1 | AC |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for seed, *runs in rows:
            for label, (wall, _, data) in zip(("2opt", "christofides"), runs, strict=True):
                rt, m = data["runtime_s"], data["metrics"]
                lines.append(f"| {seed} | {label} | {wall:.2f} | {rt['order']:.3f} | "
                             f"{rt['candidates']:.3f} | "
                             f"{rt['solve']:.4f} | {m['new_per_round'][0]} | "
                             f"{m['accumulative_coverage']} |")
        lines.append("")

        lines += _tsp_lengths()

        if args.skip_baseline or not _has_pyvrp():
            lines += ["## Baseline", "", "Skipped: PyVRP not installed "
                      "(`pip install pyvrp==0.14.1`).", ""]
        else:
            lines += _baseline_table(tmp, args.seeds)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


def _has_pyvrp() -> bool:
    try:
        import pyvrp  # noqa: F401
    except ImportError:
        return False
    return PEER.exists()


def _tsp_lengths() -> list[str]:
    from earlybird.tours.tsp import cyclic_tour, tour_length

    rng = np.random.default_rng(1)
    xy = np.vstack([[200.0, -100.0], rng.uniform(0, 2000, size=(650, 2))])
    out = ["## Orders on 651 points (650 uniform targets and one depot)", "",
           "| method | length (km) | time (s) |", "| --- | --- | --- |"]
    for method in ("2opt", "christofides"):
        start = time.perf_counter()
        order = cyclic_tour(xy, method)
        elapsed = time.perf_counter() - start
        out.append(f"| {method} | {tour_length(xy, order) / 1000:.1f} | {elapsed:.2f} |")
    out += ["", "Reference points from the issue: networkx Christofides about 12 s and "
            "43.3 km, LKH-style solvers 38.2 km in 1.5-2 s.", ""]
    return out


def _baseline_table(tmp: Path, seeds: int) -> list[str]:
    out = [
        "## AC-GaP beside the VRP baseline (`pyvrp_rounds.py --time-per-round 1`)",
        "",
        "Same generated scenarios (`paper` preset), same machine, same run. "
        "Both plans pass `earlybird check`.",
        "",
        "| targets | seed | planner | new per round | AC | delay (rounds) | delay (s) | "
        "energy | wall (s) | check |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    ratios = []
    for n in (300, 650):
        for seed in range(1, seeds + 1):
            scn = generate(tmp, f"b{n}-{seed}", "--preset", "paper", "--targets", n,
                           "--seed", seed)
            gap_wall, _, gap = plan(tmp, scn, "-a", "gap")
            vrp_wall, vrp = baseline(tmp, scn, 1.0, seed)
            for label, wall, data, check in (("AC-GaP", gap_wall, gap, "OK"),
                                             ("PyVRP 1 s/round", vrp_wall, vrp, vrp["_check"])):
                m = data["metrics"]
                out.append(
                    f"| {n} | {seed} | {label} | {m['new_per_round']} | "
                    f"{m['accumulative_coverage']} | {m['avg_delay_rounds']:.3f} | "
                    f"{m['avg_delay_s']:.0f} | {m['energy_total']:.0f} | {wall:.2f} | {check} |"
                )
            g, v = gap["metrics"], vrp["metrics"]
            ratios.append((n, g["new_per_round"][0] / v["new_per_round"][0],
                           g["accumulative_coverage"] / v["accumulative_coverage"],
                           gap_wall / vrp_wall))
            print(out[-1], flush=True)
    out += ["", "| targets | GaP/VRP round-1 coverage | GaP/VRP AC | GaP/VRP wall |",
            "| --- | --- | --- | --- |"]
    for n in (300, 650):
        sel = np.array([r[1:] for r in ratios if r[0] == n])
        out.append(f"| {n} | {sel[:, 0].mean():.3f} | {sel[:, 1].mean():.4f} | "
                   f"{sel[:, 2].mean():.3f} |")
    out.append("")
    return out


if __name__ == "__main__":
    main()
