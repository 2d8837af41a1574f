#!/usr/bin/env python3
"""Replanning between rounds (issue #12): speed and what the warm start buys.

``paper`` preset, 650 targets: the default plan, then after round 1 one
drone lost and 30 new targets; ``earlybird replan`` whole process (target
<= 1.5 s), its W(N) beside the old plan repaired (lost drone's flights
out, the new targets not flown) and beside a from-scratch ``ils`` plan of
the remaining rounds (no warm start) given the same time. Every plan is
checked by ``earlybird check``. Results go to ``benchmarks/results/replan.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3,
                    help="replan runs per seed; the table gives the median and the slowest")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "replan.md"))
    args = ap.parse_args()
    from earlybird.io.formats import plan_from_dict, read_plan_dict, read_scenario
    from earlybird.solvers import solve

    rows = []
    with TemporaryDirectory() as name:
        tmp = Path(name)
        for seed in range(1, args.seeds + 1):
            scn, plan = tmp / f"s{seed}.json", tmp / f"p{seed}.json"
            subprocess.run([*EARLYBIRD, "generate", "--seed", str(seed), "-o", str(scn)],
                           check=True, capture_output=True)
            subprocess.run([*EARLYBIRD, "plan", str(scn), "-o", str(plan)], check=True,
                           capture_output=True)
            rng = np.random.default_rng(seed)
            events = {"format": "earlybird.events/1", "after_round": 1, "events": [
                {"type": "drone_lost", "drone": "u2"},
                {"type": "targets_added", "targets": [
                    {"id": f"n{k}", "xy": rng.uniform(0, 2000, 2).round(1).tolist(),
                     "hover_s": 5.0} for k in range(30)]}]}
            ev = tmp / f"e{seed}.json"
            ev.write_text(json.dumps(events))
            new_scn, new_plan = tmp / f"s{seed}b.json", tmp / f"p{seed}b.json"
            walls = []
            for _ in range(args.repeats):
                wall, rss, out = run_child([*EARLYBIRD, "replan", str(scn), str(plan), str(ev),
                                            "-o", str(new_plan), "--scenario-out",
                                            str(new_scn)])
                walls.append(wall)
            wall = float(np.median(walls))
            ok = subprocess.run([*EARLYBIRD, "check", str(new_scn), str(new_plan)],
                                capture_output=True).returncode == 0
            w_new, w_repaired = map(float, re.search(
                r"W\(N\) ([\d.e+]+), the old plan repaired ([\d.e+]+)", out).groups())
            scenario = read_scenario(new_scn)
            replanned = plan_from_dict(read_plan_dict(new_plan), scenario)
            history = [list(r[:1]) for r in replanned.tours]
            started = time.perf_counter()
            scratch = solve(scenario, "ils", history=history, fixed_rounds=1, seed=seed,
                            time_limit=wall)
            scratch_s = time.perf_counter() - started
            rows.append((seed, wall, max(walls), rss, w_new, w_repaired, scratch.objective,
                         scratch_s, "OK" if ok else "FAILED"))
            print(rows[-1], flush=True)
    load = os.getloadavg()[0]
    lines = ["# Replanning between rounds", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_replan.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}, load average {load:.2f} at the end. "
             f"`paper` preset, 650 targets, default plan; "
             "after round 1 drone u2 is lost and 30 targets are added. `replan` is the whole "
             f"process, run {args.repeats} times per seed (median and slowest; default `ils`, "
             "warm-started from what is left of the old plan); "
             "\"repaired\" is the old plan without the lost drone's flights (new targets not "
             "flown); \"from scratch\" is `ils` on the remaining rounds without the warm start, "
             "in process, given the replan's wall time as its limit.", "",
             "| seed | replan wall median (s) | slowest (s) | peak RSS (MiB) | W replan | "
             "W repaired | W from scratch (s) | check |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for seed, wall, slowest, rss, w_new, w_rep, w_scr, scr_s, ok in rows:
        lines.append(f"| {seed} | {wall:.2f} | {slowest:.2f} | {rss:.0f} | {w_new:.0f} | "
                     f"{w_rep:.0f} | {w_scr:.0f} ({scr_s:.2f}) | {ok} |")
    lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
