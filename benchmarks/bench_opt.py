#!/usr/bin/env python3
"""Benchmarks for the exact solver and the bounds (issue: exact optimisation).

1. Fig. 12 setting: 10 drones, paper defaults otherwise, N = 20, AC-OPT on
   50, 100, 200, 300 targets: time to proven optimality (target: <= 60 s at
   300 targets; the paper reports about 7 hours with Gurobi on 16 cores).
   Measured twice: as shipped (GaP warm start), and from scratch (no warm
   start, so HiGHS must find and prove the optimum itself).
2. A tight family where several rounds matter: 200 targets in a 3000 m
   square, battery 3600, 5 drones, N = 20: time to optimality or the gap
   reached in 300 s. Then larger: the paper preset with 650 targets, and
   1000 targets in the tight family (the gap reached in 300 s).
3. For each: GaP's value, the candidate LP bound and the all-tours bound.

Each case runs in its own process; peak memory is that process's max RSS.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def worker(case: dict) -> dict:
    from earlybird.bounds.all_tours import all_tours_bound
    from earlybird.check import check_plan
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers.gap import solve_gap
    from earlybird.solvers.opt import candidate_lp_bound, solve_opt

    s = generate_scenario(case["preset"], seed=case["seed"], **case["params"])
    t = time.perf_counter()
    gap = solve_gap(s)
    gap_s = time.perf_counter() - t
    t = time.perf_counter()
    opt = solve_opt(s, time_limit=case["time_limit"], warm_start=case["warm_start"])
    opt_s = time.perf_counter() - t
    assert check_plan(s, opt.plan).ok and check_plan(s, gap.plan).ok
    t = time.perf_counter()
    lp = candidate_lp_bound(s)
    lp_s = time.perf_counter() - t
    t = time.perf_counter()
    at = all_tours_bound(s).value
    at_s = time.perf_counter() - t
    return {"gap": gap.objective, "gap_s": gap_s, "opt": opt.objective, "opt_s": opt_s,
            "status": opt.status.value, "bound": opt.bound, "lp": lp, "lp_s": lp_s,
            "all_tours": at, "all_tours_s": at_s,
            "covered_r1": opt.plan.metrics.new_per_round[:1],
            "candidates": opt.params["candidates"]}


def run_case(case: dict) -> tuple[dict, float, float]:
    wall, rss, out = run_child([sys.executable, __file__, "--worker", json.dumps(case)])
    return json.loads(out.strip().splitlines()[-1]), wall, rss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "opt.md"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tight-limit", type=float, default=300.0)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(json.loads(args.worker))))
        return
    lines = [
        "# Exact solver and bounds benchmarks",
        "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_opt.py` on {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; HiGHS single-threaded. Each case is its "
        "own process; RSS is its peak.",
        "",
        "Columns: GaP and OPT values of W(N) (AC weights), OPT status and time (the "
        "solve alone, after candidates), the bound HiGHS proved, the LP bound over the "
        "same candidates, the all-tours bound (`earlybird.bounds.all_tours`), and the process's "
        "wall time and peak RSS.",
        "",
    ]
    header = ("| targets | seed | warm start | candidates | GaP | OPT | status | OPT time (s) | "
              "OPT bound | LP bound | all-tours bound | wall (s) | peak RSS (MiB) |")
    rule = "|" + " --- |" * 13
    sections = [
        ("## Fig. 12 setting: 10 drones, N = 20 (target: proven optimal in <= 60 s at 300)",
         [dict(preset="fig12", seed=seed, params={"targets": n}, time_limit=600.0,
               warm_start=warm)
          for n in (50, 100, 200, 300) for seed in range(1, args.seeds + 1)
          for warm in (True, False)]),
        (f"## Tight family: 200 targets, 3000 m square, battery 3600, 5 drones, N = 20 "
         f"(limit {args.tight_limit:g} s)",
         [dict(preset="paper", seed=seed, params={"targets": 200, "side_m": 3000.0,
                                                  "battery": 3600.0},
               time_limit=args.tight_limit, warm_start=True)
          for seed in range(1, args.seeds + 1)]),
        ("## Larger: `paper` preset, 650 targets, 5 drones, N = 20 (limit 300 s)",
         [dict(preset="paper", seed=seed, params={"targets": 650}, time_limit=300.0,
               warm_start=True) for seed in range(1, args.seeds + 1)]),
        ("## Hard: 1000 targets, 3000 m square, battery 3600, 5 drones, N = 20 (limit 300 s)",
         [dict(preset="paper", seed=1, params={"targets": 1000, "side_m": 3000.0,
                                               "battery": 3600.0},
               time_limit=300.0, warm_start=True)]),
    ]
    for title, cases in sections:
        lines += [title, "", header, rule]
        for case in cases:
            r, wall, rss = run_case(case)
            row = (f"| {case['params']['targets']} | {case['seed']} | "
                   f"{'GaP' if case['warm_start'] else 'none'} | {r['candidates']} | "
                   f"{r['gap']:.0f} | {r['opt']:.0f} | {r['status']} | {r['opt_s']:.2f} | "
                   f"{r['bound']:.1f} | {r['lp']:.1f} | {r['all_tours']:.1f} | {wall:.1f} | "
                   f"{rss:.0f} |")
            lines.append(row)
            print(row, flush=True)
        lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
