#!/usr/bin/env python3
"""Certified gaps (issue #13): the route bound and the tour LP beside the all-tours bound.

For each instance: our plan (``plan -a ils`` with a time limit), then
``earlybird bound SCENARIO PLAN --json --time-limit S`` as a whole process
(its wall time and peak RSS), which computes the all-tours bound and the
route bound, or beyond 400 reachable targets the tour LP instead, in the
same run. The certified gap is (bound - W) / bound of the
best valid bound. Families:

- ``top``: the Team Orienteering set 7 (Chao, Golden and Wasil 1996), all 60
  (goal: mean gap <= 2 %, every gap <= 5 %, bound time <= 60 s);
- ``tight``: 1000 targets, 3000 m square, battery 3600, 5 drones, N = 20
  (goal: gap <= 1.5 %, bound time <= 300 s);
- ``paper``: the paper preset, 650 targets (goal: below the trivial 13000
  when round 1 cannot hold every target);
- ``area``: 8,888 points (a 3 km x 3 km area at 40 m), 10 drones, N = 20
  (issue #32, item 13: ``--time-limit 10`` honoured, a valid bound printed);
- ``open``: flights that land elsewhere (issue #36), the tuning instances of
  ``bench_top_open.py --own``: set 7 with its end point moved (``o7.*``) and
  the generated maps (``g.*``); the bound at ``--top-limit``. Sets 4-6 stay
  held out.

Results go to ``benchmarks/results/bounds.md``; rows are printed as they
come, and ``--resume`` keeps the rows of an interrupted run (read back from
the output file's table) so a long run loses nothing.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
TOP = SHARED / "benchmarks" / "top-set7"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]
HEADER = ("| family | instance | plan W | all-tours bound | route bound | tour LP bound | best | "
          "gap all-tours (%) | certified gap (%) | bound wall (s) | peak RSS (MiB) | "
          "route bound stop | tour LP stop |")
NOTES = ("<!-- notes -->", "<!-- /notes -->")
"""Text between these lines of the results file is kept when it is rewritten."""


def _row(family: str, name: str, scn: Path, plan: Path, limit: float) -> str:
    wall, rss, out = run_child([*EARLYBIRD, "bound", str(scn), str(plan), "--json",
                                "--time-limit", str(limit)])
    data = json.loads(out)
    w = json.loads(plan.read_text())["metrics"]["weighted_coverage"]
    at = data["bounds"].get("all_tours_bound", float("nan"))
    rb = data["bounds"].get("route_bound")
    tb = data["bounds"].get("tour_lp_bound")
    gap_at = 100 * max(0.0, (at - w) / at) if at > 0 else 0.0
    stop = data.get("route_bound_run", {}).get("stopped", "")
    tour_stop = data.get("tour_lp_bound_run", {}).get("stopped", "-")
    tour = "-" if tb is None else f"{tb:.1f}"
    route = "-" if rb is None else f"{rb:.1f}"
    stop = stop or "-"
    return (f"| {family} | {name} | {w:.0f} | {at:.1f} | {route} | {tour} | {data['tight']} | "
            f"{gap_at:.2f} | {100 * data['gap']:.2f} | {wall:.1f} | {rss:.0f} | {stop} | "
            f"{tour_stop} |")


def _cells(row: str) -> list[str]:
    """A table row's cells; rows from before the tour LP column get "-" there."""
    cells = [c.strip() for c in row.strip().strip("|").split("|")]
    if len(cells) == 11:
        cells = [*cells[:5], "-", *cells[5:], "-"]
    return cells


def _plan(scn: Path, out: Path, limit: float) -> None:
    subprocess.run([*EARLYBIRD, "plan", str(scn), "-a", "ils", "--time-limit", str(limit),
                    "-o", str(out)], check=True, stdout=subprocess.DEVNULL)


def _instances(families: list[str], seeds: int, tmp: Path):
    if "top" in families:
        names = sorted(r["instance"] for r in csv.DictReader((TOP / "chao1996.csv").open()))
        for name in names:
            yield "top", name, ["convert", "--from", "top", str(TOP / f"{name}.txt")]
    if "tight" in families:
        for seed in range(1, seeds + 1):
            yield "tight", f"seed {seed}", ["generate", "--seed", str(seed), "--targets", "1000",
                                             "--side-m", "3000", "--battery", "3600",
                                             "--drones", "5", "--rounds", "20"]
    if "paper" in families:
        for seed in range(1, seeds + 1):
            yield "paper", f"seed {seed}", ["generate", "--seed", str(seed)]
    if "open" in families:
        from bench_top_open import generated_instances, own_instances

        for path in own_instances(tmp) + generated_instances(tmp):
            yield "open", path.stem, ["convert", "--from", "top", str(path)]
    if "area" in families:
        for seed in range(1, seeds + 1):
            yield "area", f"seed {seed}", ["generate", "--seed", str(seed), "--targets", "8888",
                                            "--drones", "10", "--side-m", "3000",
                                            "--hover-s", "0"]


def _summary(rows: list[str]) -> list[str]:
    lines = []
    by_family: dict[str, list[list[str]]] = {}
    for row in rows:
        cells = _cells(row)
        by_family.setdefault(cells[0], []).append(cells)
    for family, cells in by_family.items():
        gaps = [float(c[8]) for c in cells]
        old = [float(c[7]) for c in cells]
        walls = [float(c[9]) for c in cells]
        proven = sum(g <= 1e-9 for g in gaps)
        tight = ", ".join(f"{key} {sum(c[6] == key for c in cells)}"
                          for key in ("route_bound", "tour_lp_bound", "all_tours_bound"))
        lines.append(f"- {family} ({len(cells)} instances): certified gap mean "
                     f"{sum(gaps) / len(gaps):.2f} %, worst {max(gaps):.2f} % (all-tours alone: "
                     f"mean {sum(old) / len(old):.2f} %, worst {max(old):.2f} %); the best "
                     f"bound: {tight}; proven optimal (gap 0) {proven}; bound wall at most "
                     f"{max(walls):.1f} s.")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="top,tight,paper")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--top-limit", type=float, default=50.0,
                    help="route bound time limit on TOP (s)")
    ap.add_argument("--tight-limit", type=float, default=240.0)
    ap.add_argument("--paper-limit", type=float, default=60.0)
    ap.add_argument("--area-limit", type=float, default=10.0)
    ap.add_argument("--plan-limit", type=float, default=10.0, help="ils time limit (s)")
    ap.add_argument("--instances", default="",
                    help="only instances whose name contains one of these (comma-separated, "
                         "e.g. p7.2,p7.3.r)")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "bounds.md"))
    args = ap.parse_args()
    out = Path(args.out)
    rows: list[str] = []
    notes: list[str] = []
    if out.exists():
        text = out.read_text()
        if NOTES[0] in text and NOTES[1] in text:
            notes = [NOTES[0], *text.split(NOTES[0])[1].split(NOTES[1])[0].strip("\n")
                     .splitlines(), NOTES[1], ""]
    if args.resume and out.exists():
        rows = ["| " + " | ".join(_cells(line)) + " |" for line in out.read_text().splitlines()
                if line.startswith("| ") and not line.startswith(("| family", "| ---"))]
    done = {tuple(_cells(row)[:2]) for row in rows}
    limits = {"top": args.top_limit, "tight": args.tight_limit, "paper": args.paper_limit,
              "area": args.area_limit, "open": args.top_limit}
    started = time.time()

    def write() -> None:
        lines = ["# Certified gaps: the route bound and the tour LP beside the all-tours bound", "",
                 f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
                 f"`benchmarks/bench_bounds.py` on {platform.machine()}, {os.cpu_count()} "
                 f"cores, Python {platform.python_version()}. Plan: `plan -a ils "
                 f"--time-limit {args.plan_limit:g}`; bound: `earlybird bound SCENARIO PLAN "
                 f"--json --time-limit S` as a whole process (S = {args.top_limit:g} s on TOP "
                 f"and open, "
                 f"{args.tight_limit:g} s on tight, {args.paper_limit:g} s on paper, "
                 f"{args.area_limit:g} s on area), which "
                 "computes every bound in one run; the certified gap is that of the best "
                 "valid bound.", "", *notes, *_summary(rows), "", HEADER,
                 "|" + " --- |" * 13, *rows, ""]
        out.write_text("\n".join(lines) + "\n")

    with TemporaryDirectory() as name:
        tmp = Path(name)
        for family, inst, make in _instances(args.families.split(","), args.seeds, tmp):
            wanted = args.instances.split(",")
            if (family, inst) in done or not any(w in inst for w in wanted):
                continue
            scn = tmp / "s.json"
            plan = tmp / "p.json"
            subprocess.run([*EARLYBIRD, *make, "-o", str(scn)], check=True,
                           stdout=subprocess.DEVNULL)
            _plan(scn, plan, args.plan_limit)
            rows.append(_row(family, inst, scn, plan, limits[family]))
            print(rows[-1], flush=True)
            write()
    write()
    print(f"done in {time.time() - started:.0f} s; wrote {out}")


if __name__ == "__main__":
    main()
