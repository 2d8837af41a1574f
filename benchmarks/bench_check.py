#!/usr/bin/env python3
"""The checker on a large map with no-fly zones, beside a reference commit.

Generates ``--targets`` targets with ``--zones`` no-fly zones, plans it once
with tctpa (the fastest solver at that size), then runs ``earlybird check``
as a whole process with the reference tree (a temporary git worktree, the
same venv) and with the current tree, alternating; records wall time and
peak memory (``/usr/bin/time``) in ``benchmarks/results/check.md``. Both
checks must say OK.

    python benchmarks/bench_check.py --reference 7744049
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _timed(src: Path, argv: list[str]) -> tuple[float, float, str]:
    """(seconds, peak MB, stdout) of ``python -m earlybird.cli argv`` with ``src`` first."""
    done = subprocess.run(["/usr/bin/time", "-f", "TIMED %e %M", sys.executable, "-m",
                           "earlybird.cli", *argv], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(src)}, check=True)
    seconds, kb = re.search(r"TIMED ([\d.]+) (\d+)", done.stderr).groups()
    return float(seconds), int(kb) / 1024, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True)
    parser.add_argument("--targets", type=int, default=11000)
    parser.add_argument("--zones", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/check.md"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        scn, plan = tmp_path / "s.json", tmp_path / "p.json"
        cur = REPO / "src"
        _timed(cur, ["generate", "--targets", str(args.targets), "--side-m", "6000",
                     "--battery", "20000", "--no-fly", str(args.zones), "--seed", "3",
                     "-o", str(scn)])
        _timed(cur, ["plan", str(scn), "-a", "tctpa", "-o", str(plan)])
        ref = tmp_path / "ref"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(ref), args.reference],
                       cwd=REPO, check=True)
        try:
            runs: dict[str, list[tuple[float, float]]] = {"ref": [], "cur": []}
            for _ in range(args.repeats):
                for key, src in (("ref", ref / "src"), ("cur", cur)):
                    seconds, mb, out = _timed(src, ["check", str(scn), str(plan)])
                    if ": OK" not in out:
                        raise SystemExit(f"{key}: the check did not pass: {out}")
                    runs[key].append((seconds, mb))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(ref)], cwd=REPO,
                           check=False)
    med = {k: (statistics.median(s for s, _ in v), max(m for _, m in v)) for k, v in runs.items()}
    Path(args.out).write_text("\n".join([
        "# The checker on a large map with no-fly zones", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_check.py --reference {args.reference}` on {platform.machine()}, "
        f"{os.cpu_count()} cores: `generate --targets {args.targets} --side-m 6000 "
        f"--battery 20000 --no-fly {args.zones} --seed 3`, planned with tctpa, then "
        f"`earlybird check` as a whole process, {args.repeats} runs each tree alternating "
        "(median wall time, largest peak memory); both say OK.", "",
        "| tree | check wall (s) | peak memory (MB) |", "| --- | --- | --- |",
        f"| {args.reference} | {med['ref'][0]:.2f} | {med['ref'][1]:.0f} |",
        f"| now | {med['cur'][0]:.2f} | {med['cur'][1]:.0f} |", "",
        "The checker used to build the solvers' S x S leg matrix around the zones; it now "
        "computes the plan's legs one by one on a copy of the scenario "
        "(`check.referee`, `model.distances.PairLegs`).", ""]))
    print(f"check: {med['ref'][0]:.2f} s / {med['ref'][1]:.0f} MB ({args.reference}) against "
          f"{med['cur'][0]:.2f} s / {med['cur'][1]:.0f} MB (now); wrote {args.out}")


if __name__ == "__main__":
    main()
