#!/usr/bin/env python3
"""Team Orienteering with different start and end points (issue 36): Chao,
Golden and Wasil's sets 4, 5 and 6, held out, with the defaults.

Every instance of ``benchmarks/data/top-sets-4-6`` with a best known score
(154 of 180; the others have no reachable customer) is converted
(``earlybird convert --from top``: drones land at the end point), planned
with ``plan --time-limit 10`` as a whole process, and checked
(``earlybird check``); its score is compared with the best known. Optionally
(``--own``) the tuning instances first: set 7 with its end point moved.

Results go to ``benchmarks/results/top-open.md`` (and ``top-open.json``).
"""

from __future__ import annotations

import argparse
import csv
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

DATA = HERE / "data" / "top-sets-4-6"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def run(tmp: Path, source: Path, limit: float) -> tuple[float, float, bool]:
    """(score, whole-process seconds, check OK) of the default plan."""
    scn = tmp / f"{source.stem}.json"
    subprocess.run([*EARLYBIRD, "convert", "--from", "top", str(source), "-o", str(scn)],
                   check=True, stdout=subprocess.DEVNULL)
    out = tmp / f"{source.stem}-plan.json"
    wall, _, _ = run_child([*EARLYBIRD, "plan", str(scn), "--time-limit", f"{limit:g}",
                            "-o", str(out)])
    score = float(json.loads(out.read_text())["metrics"]["weighted_coverage"])
    ok = subprocess.run([*EARLYBIRD, "check", str(scn), str(out)],
                        capture_output=True).returncode == 0
    return score, wall, ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--only", default="", help="a prefix of the instances (p4, p5.3...)")
    args = ap.parse_args()
    best = {r["instance"]: float(r["best_known"])
            for r in csv.DictReader((DATA / "best_known.csv").open())}
    names = [n for n in sorted(best) if n.startswith(args.only)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for name in names:
            score, wall, ok = run(tmp, DATA / f"{name}.txt", args.time_limit)
            rows.append({"instance": name, "best_known": best[name], "score": score,
                         "wall_s": wall, "check": ok})
            gap = 100 * (best[name] - score) / best[name]
            print(f"{name}: {score:.0f} / {best[name]:.0f} ({gap:.2f} % below), {wall:.1f} s, "
                  f"{'OK' if ok else 'CHECK FAILED'}", flush=True)
    reached = sum(r["score"] >= r["best_known"] - 1e-9 for r in rows)
    worst = max((100 * (r["best_known"] - r["score"]) / r["best_known"] for r in rows),
                default=0.0)
    checked = sum(r["check"] for r in rows)
    out = {"recorded": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "machine": platform.platform(), "time_limit": args.time_limit, "rows": rows,
           "reached": reached, "instances": len(rows), "worst_gap_pct": worst,
           "checked": checked}
    suffix = f"-{args.only}" if args.only else ""
    (HERE / "results" / f"top-open{suffix}.json").write_text(json.dumps(out, indent=1) + "\n")
    lines = ["# Team Orienteering sets 4-6 (start and end differ; held out)", "",
             f"Recorded {out['recorded']} by `benchmarks/bench_top_open.py`: `convert --from "
             f"top`, `plan --time-limit {args.time_limit:g}` (the defaults) as a whole process, "
             "`check`. Best known: `benchmarks/data/top-sets-4-6/best_known.csv`.", "",
             f"**Best known reached on {reached} of {len(rows)} instances "
             f"({100 * reached / max(len(rows), 1):.1f} %); the worst is {worst:.2f} % below; "
             f"{checked} of {len(rows)} plans pass `earlybird check`; slowest "
             f"{max((r['wall_s'] for r in rows), default=0):.1f} s.**", "",
             "| instance | best known | score | below (%) | wall s | check |",
             "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        gap = 100 * (r["best_known"] - r["score"]) / r["best_known"]
        lines.append(f"| {r['instance']} | {r['best_known']:.0f} | {r['score']:.0f} | "
                     f"{gap:.2f} | {r['wall_s']:.1f} | {'OK' if r['check'] else 'FAIL'} |")
    (HERE / "results" / f"top-open{suffix}.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
