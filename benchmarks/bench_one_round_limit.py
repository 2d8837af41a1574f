#!/usr/bin/env python3
"""The time limit on large one-round maps (``plan --time-limit S``, whole processes).

A one-round plan ends with a recombination of the pooled flights by HiGHS,
which looks at its clock only now and then; on maps of thousands of
targets it ran past the limit. For each map (``generate --preset paper
--rounds 1`` at 1,000, 2,500, 5,000 and 20,000 targets), ``plan --time-limit S``
for each S of ``--limits``, on this tree and, with ``--old PATH`` (a
checkout of an earlier commit), on that tree too, in the same run and with
the same interpreter (``bench_hardening._child``): wall seconds, wall / S,
the plan's W(N) and its check. Results go to
``benchmarks/results/one-round-limit.md``.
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

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
from bench_hardening import _child  # noqa: E402

MAPS = {1000: 2000, 2500: 3000, 5000: 4000, 20000: 6000}
"""Targets and the side of their square (m)."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, help="a checkout of an earlier commit to compare with")
    ap.add_argument("--limits", default="5,10")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "one-round-limit.md"))
    args = ap.parse_args()
    trees = [("this tree", REPO)]
    if args.old:
        name = subprocess.run(["git", "-C", str(args.old), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip() or "old"
        trees.append((name, args.old))
    rows = []
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        for targets, side in MAPS.items():
            scn = tmp / f"t{targets}.json"
            subprocess.run([sys.executable, "-m", "earlybird.cli", "generate", "--preset",
                            "paper", "--targets", str(targets), "--side-m", str(side),
                            "--rounds", "1", "--seed", "36", "-o", str(scn)], check=True,
                           stdout=subprocess.DEVNULL)
            for limit in (float(x) for x in args.limits.split(",")):
                for repeat in range(args.repeats):
                    for label, tree in trees:
                        out = tmp / "plan.json"
                        out.unlink(missing_ok=True)
                        r = _child(["plan", str(scn), "--time-limit", f"{limit:g}", "-o",
                                    str(out)], tree, 10 * limit + 60)
                        w = (json.loads(out.read_text())["metrics"]["weighted_coverage"]
                             if out.exists() else None)
                        ok = out.exists() and subprocess.run(
                            [sys.executable, "-m", "earlybird.cli", "check", str(scn), str(out)],
                            capture_output=True).returncode == 0
                        rows.append((targets, limit, repeat, label, r, w, ok))
                        print(rows[-1], flush=True)
    lines = ["# The time limit on large one-round maps", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_one_round_limit.py` on {platform.machine()}, "
             f"{os.cpu_count()} cores, Python {platform.python_version()}: whole processes, "
             + ("this tree and commit `" + trees[1][0] + "` in the same run, one after the other"
                if args.old else "this tree") + " (module docstring).", "",
             "| targets | limit (s) | run | tree | wall (s) | wall / limit | W(N) | check |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for targets, limit, repeat, label, r, w, ok in rows:
        wall = "-" if r["wall"] is None else f"{r['wall']:.2f}"
        ratio = "-" if r["wall"] is None else f"{r['wall'] / limit:.3f}"
        lines.append(f"| {targets:,} | {limit:g} | {repeat + 1} | {label} | {wall} | {ratio} | "
                     f"{'-' if w is None else f'{w:g}'} | {'OK' if ok else 'FAILED'} |")
    lines.append("")
    for label, _ in trees:
        walls = [r["wall"] / limit for _, limit, _, lab, r, _, _ in rows
                 if lab == label and r["wall"] is not None]
        if walls:
            lines.append(f"- {label}: wall / limit at most {max(walls):.3f} "
                         f"(mean {sum(walls) / len(walls):.3f}) over {len(walls)} runs.")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
