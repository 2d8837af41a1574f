#!/usr/bin/env python3
"""Landing points on a map too large for the landing view (issue 36): ``ils``
ends its routes at the landing points itself.

A generated map of ``--targets`` points (the paper preset's drones and
batteries, a larger side), planned twice with ``plan --time-limit T`` as a
whole process: every drone landing at a point across the map from its depot,
and coming home (the same map without ``landing``), side by side in the same
run. Each plan is checked (``earlybird check``); ``gap``'s one-line refusal of
the landing map is recorded too. Results go to
``benchmarks/results/landing-large.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _measure import run_child  # noqa: E402

EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def plan(scn: Path, out: Path, limit: float) -> dict:
    wall, rss, _ = run_child([*EARLYBIRD, "plan", str(scn), "--time-limit", f"{limit:g}",
                              "-o", str(out)])
    metrics = json.loads(out.read_text())["metrics"]
    ok = subprocess.run([*EARLYBIRD, "check", str(scn), str(out)],
                        capture_output=True).returncode == 0
    return {"wall_s": wall, "rss_mib": rss, "W": metrics["weighted_coverage"],
            "covered": metrics["total_coverage"], "check": ok}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=20_000)
    ap.add_argument("--side-m", type=float, default=6000.0)
    ap.add_argument("--time-limit", type=float, default=30.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        home = tmp / "home.json"
        subprocess.run([*EARLYBIRD, "generate", "--preset", "paper", "--targets",
                        str(args.targets), "--side-m", f"{args.side_m:g}", "--seed", "36",
                        "-o", str(home)], check=True, stdout=subprocess.DEVNULL)
        data = json.loads(home.read_text())
        for d in data["drones"]:  # across the map from each depot
            x, y = d["depot"]
            d["landing"] = [args.side_m - x, args.side_m + 100.0]
        away = tmp / "away.json"
        away.write_text(json.dumps(data))
        rows = {"landing points": plan(away, tmp / "away-plan.json", args.time_limit),
                "home": plan(home, tmp / "home-plan.json", args.time_limit)}
        gap = subprocess.run([*EARLYBIRD, "plan", str(away), "-a", "gap", "-o",
                              str(tmp / "gap.json")], capture_output=True, text=True)
    a, h = rows["landing points"], rows["home"]
    lines = ["# Landing points on a large map (ils without the landing view)", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_landing_large.py` on {platform.machine()}: `generate "
             f"--preset paper --targets {args.targets} --side-m {args.side_m:g} --seed 36`; "
             "each drone lands across the map (x mirrored, y beyond the far side); "
             f"`plan --time-limit {args.time_limit:g}` as a whole process, then `check`.", "",
             "| flights | W(N) | covered | wall s | peak RSS MiB | check |",
             "| --- | --- | --- | --- | --- | --- |"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['W']:.0f} | {r['covered']} | {r['wall_s']:.1f} | "
                     f"{r['rss_mib']:.0f} | {'OK' if r['check'] else 'FAIL'} |")
    lines += ["", f"Landing points / home: wall {a['wall_s'] / h['wall_s']:.2f}x, peak "
              f"memory {a['rss_mib'] / h['rss_mib']:.2f}x. W(N) is lower with the landing "
              "points by construction: every flight crosses the map to land beyond its far "
              "side, which costs battery that a flight coming home near its depot spends "
              "on targets. What is measured is that such a map is planned and checked at "
              "all, at the same time and memory as coming home.", "",
              f"`plan -a gap` on the landing map: exit {gap.returncode}, "
              f"`{gap.stderr.strip()}`"]
    (HERE / "results" / "landing-large.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
