#!/usr/bin/env python3
"""TCTPA speed and its comparison with AC-GaP (issue: TCTPA baseline).

Whole-process wall time of ``earlybird plan -a tctpa`` on the ``paper``
preset with 650 targets, 5 drones, N = 20 (target <= 2 s), beside AC-GaP on
the same scenarios: first-round coverage, completion round, AC, delays,
flight time, targets dropped by the battery.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "tctpa.md"))
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    lines = [
        "# TCTPA benchmarks",
        "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_tctpa.py` on {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}. Whole-process wall times; every plan passes "
        "`earlybird check`.",
        "",
        "| targets | seed | planner | wall (s) | new per round | completion | AC | "
        "delay (rounds) | delay (s) | flight time (s) | dropped |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for n in (225, 650):
            for seed in range(1, args.seeds + 1):
                scn = tmp / f"s{n}-{seed}.json"
                subprocess.run([*EARLYBIRD, "generate", "--preset", "paper", "--targets",
                                str(n), "--seed", str(seed), "-o", str(scn)], check=True,
                               stdout=subprocess.DEVNULL)
                for algorithm in ("tctpa", "gap"):
                    out = tmp / f"{algorithm}.json"
                    wall, _, _ = run_child([*EARLYBIRD, "plan", str(scn), "-a", algorithm,
                                            "-o", str(out)])
                    subprocess.run([*EARLYBIRD, "check", str(scn), str(out)], check=True,
                                   stdout=subprocess.DEVNULL)
                    data = json.loads(out.read_text())
                    m = data["metrics"]
                    row = (f"| {n} | {seed} | {data['algorithm']} | {wall:.2f} | "
                           f"{m['new_per_round']} | {m['completion_round']} | "
                           f"{m['accumulative_coverage']} | {m['avg_delay_rounds']:.2f} | "
                           f"{m['avg_delay_s']:.0f} | {m['flight_time_s']:.0f} | "
                           f"{data.get('dropped', 0)} |")
                    lines.append(row)
                    print(row, flush=True)
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
