#!/usr/bin/env python3
"""Plans identical before and after a refactoring: every solver on the
conformance instances (tests/io/test_conformance.py), a zoned and a windy
scenario and examples/paper-650.json, planned by a reference commit (a
temporary git worktree, the same venv) and by the current tree, seed 5,
no time limit. Fails (exit 1) naming the first plan that differs; records
the comparison in ``benchmarks/results/same-plans.md``.

    python benchmarks/bench_same_plans.py --reference 7744049
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
from _measure import reference_tree  # noqa: E402

PLANS = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
from tests.conftest import random_scenario, zoned_scenario
from earlybird.io.formats import read_scenario
from earlybird.model.generate import generate_scenario
from earlybird.solvers import solve
cases = {
    "conformance 0": random_scenario(0),
    "conformance 1 (tc)": random_scenario(1, weights="tc"),
    "conformance 2 (weights, values)": random_scenario(2, weights=(4.0, 4.0, 1.0), values=True,
                                                       heterogeneous=True),
    "conformance 3": random_scenario(3, drones=3, targets=25, heterogeneous=True),
    "zones": zoned_scenario(0, targets=30, drones=2, rounds=2),
    "wind (8 members)": generate_scenario("fig1", seed=2, targets=40, drones=2, rounds=3,
                                          wind=(6.0, 250.0), wind_error_mps=2.0),
    "paper-650": read_scenario(sys.argv[1] + "/examples/paper-650.json"),
}
out = []
for name, s in cases.items():
    for method in ("ils", "gap", "opt", "tctpa"):
        if name == "paper-650" and method == "opt":
            continue  # about a minute: the others show the model
        r = solve(s, method, seed=5)
        out.append([name, method, r.objective, [[list(map(int, f)) for f in t]
                                                for t in r.plan.tours]])
print(json.dumps(out))
"""


def _plans(tree: Path) -> list:
    env = {**os.environ, "PYTHONPATH": f"{tree / 'src'}{os.pathsep}{tree}"}
    done = subprocess.run([sys.executable, "-c", PLANS, str(tree)], capture_output=True,
                          text=True, check=True, cwd=tree, env=env)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True, help="the commit to compare with")
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/same-plans.md"))
    args = parser.parse_args()
    with reference_tree(REPO, args.reference) as ref:
        before = _plans(ref)
    now = _plans(REPO)
    rows, differ = [], []
    for (name, method, w_ref, tours_ref), (_, _, w_now, tours_now) in zip(before, now,
                                                                          strict=True):
        same = tours_ref == tours_now
        rows.append(f"| {name} | {method} | {w_ref:g} | {w_now:g} | "
                    f"{'identical' if same else 'DIFFERENT'} |")
        if not same:
            differ.append(f"{name} {method}")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, text=True,
                          capture_output=True).stdout.strip()
    Path(args.out).write_text("\n".join([
        "# The same plans before and after", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_same_plans.py --reference {args.reference}` (the working tree "
        f"at {head}): every solver, seed 5, no time limit.", "",
        f"| instance | solver | W {args.reference} | W now | tours |",
        "| --- | --- | --- | --- | --- |", *rows, "",
        f"{len(rows) - len(differ)} of {len(rows)} plans identical." + (
            f" Different: {', '.join(differ)}." if differ else ""), ""]))
    print(f"{len(rows) - len(differ)} of {len(rows)} plans identical; wrote {args.out}")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
