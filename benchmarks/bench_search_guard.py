#!/usr/bin/env python3
"""The default planner's search beside a recorded reference, in one run (issue 27).

The reference is commit 177d164 (the last before restricted airspace), checked
out into a temporary git worktree and run by the same interpreter (the same
venv, so the same numba, numpy and CPU). For each instance and seed, the
reference and the current tree plan it alternately in fresh processes, a
warm-up first (each tree's kernels compiled into its own cache); the table
gives each one's ``search`` phase (the solver's own clock) and W(N), and
their ratio. Plans must be identical (same seed, same iterations): the
benchmark fails if the W or the tours differ.

Instances: the tight 1000-target family (``generate --preset paper --targets
1000 --side-m 3000 --battery 3600``, seeds 31-33) and paper-650
(``examples/paper-650.json``). Results go to
``benchmarks/results/search-guard.md``. Target (issue 27): ratio <= 1.05 on
tight-1000; the windless path of later work must stay within 5 % of it.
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

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
from _measure import reference_tree  # noqa: E402

REFERENCE = "177d164"

PLAN = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
from earlybird.solvers import solve
try:
    from earlybird.io.formats import read_scenario
except ImportError:
    from earlybird.io import read_scenario
scenario = read_scenario(sys.argv[2])
result = solve(scenario, "ils", seed=int(sys.argv[3]))
print(json.dumps({"search": result.plan.runtime_s.get("search"),
                  "total": result.plan.runtime_s.get("total"),
                  "w": result.plan.metrics.weighted_coverage,
                  "tours": [[list(map(int, f)) for f in t] for t in result.plan.tours]}))
"""


def _plan(src: Path, scenario: Path, seed: int) -> dict:
    done = subprocess.run([sys.executable, "-c", PLAN, str(src), str(scenario), str(seed)],
                          capture_output=True, text=True, check=True, cwd=src.parent,
                          env={**os.environ, "PYTHONPATH": str(src)})
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="31,32,33")
    parser.add_argument("--repeats", type=int, default=2,
                        help="runs of each tree per instance (alternating); median taken")
    parser.add_argument("--reference", default=REFERENCE,
                        help=f"the commit to compare with (default {REFERENCE}, issue 27)")
    parser.add_argument("--title", default="the pre-airspace reference")
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/search-guard.md"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, reference_tree(REPO, args.reference) as ref:
        rows = _measure(Path(tmp), ref / "src", REPO / "src", args)
    _write(rows, args.out, args.reference, args.title)


def _measure(tmp: Path, ref: Path, cur: Path, args: argparse.Namespace) -> list[tuple]:
    instances = []
    for seed in (int(s) for s in args.seeds.split(",")):
        path = tmp / f"tight-{seed}.json"
        subprocess.run([sys.executable, "-m", "earlybird.cli", "generate", "--preset", "paper",
                        "--targets", "1000", "--side-m", "3000", "--battery", "3600",
                        "--seed", str(seed), "-o", str(path)], check=True,
                       capture_output=True, env={**os.environ, "PYTHONPATH": str(cur)})
        instances.append((f"tight-1000 seed {seed}", path, seed))
    instances.append(("paper-650", REPO / "examples" / "paper-650.json", 0))
    warm = instances[-1]
    for src in (ref, cur):  # compile or load each tree's kernels once
        _plan(src, warm[1], warm[2])
    rows = []
    for name, path, seed in instances:
        times: dict[str, list[float]] = {"ref": [], "cur": []}
        plans = {}
        for _ in range(args.repeats):
            for key, src in (("ref", ref), ("cur", cur)):
                out = _plan(src, path, seed)
                times[key].append(out["search"])
                plans[key] = (out["w"], out["tours"])
        if plans["ref"] != plans["cur"]:
            raise SystemExit(f"{name}: the plans differ (W {plans['ref'][0]} against "
                             f"{plans['cur'][0]})")
        ref_s, cur_s = statistics.median(times["ref"]), statistics.median(times["cur"])
        rows.append((name, plans["cur"][0], ref_s, cur_s, cur_s / ref_s))
        print(f"{name}: W {plans['cur'][0]:.0f}, search {ref_s:.2f} s ({args.reference}) against "
              f"{cur_s:.2f} s (now): ratio {cur_s / ref_s:.3f}", flush=True)
    return rows


def _write(rows: list[tuple], out: str, reference: str, title: str) -> None:
    lines = [
        f"# Search phase beside {title}", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_search_guard.py` on {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}. Default `ils`, same "
        f"seed, fresh processes alternating between commit {reference} and the current "
        "tree, median of the runs; the plans are asserted identical.", "",
        f"| instance | W(N) | search {reference} (s) | search now (s) | ratio |",
        "| --- | --- | --- | --- | --- |",
        *(f"| {n} | {w:.0f} | {r:.2f} | {c:.2f} | {q:.3f} |" for n, w, r, c, q in rows), ""]
    Path(out).write_text("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
