#!/usr/bin/env python3
"""Team Orienteering with different start and end points (issue 36): Chao,
Golden and Wasil's sets 4, 5 and 6, held out, with the defaults.

Every instance of ``benchmarks/data/top-sets-4-6`` with a best known score
(154 of 180; the others have no reachable customer) is converted
(``earlybird convert --from top``: drones land at the end point), planned
with ``plan --time-limit 10`` as a whole process, and checked
(``earlybird check``); its score is compared with the best known.

``--own`` runs the tuning instances instead (what the planner may be tuned
on, sets 4-6 being held out): Chao's set 7 (``../shared/benchmarks/top-set7``)
with its end point moved to a seeded point of the customers' bounding box at
least a third of its diagonal from the start (:func:`own_instances`), and
random maps of the shape of set 4 (:func:`generated_instances`). They have
no best known score: ``--own --reference`` records the best of longer runs
with several seeds (``--time-limit 45 --first-seed 1 --seeds 2``) in
``benchmarks/results/top-own-reference.json``, against which ``--own``
compares the defaults (``--seeds 3 --jobs 2 --out runs.json``: the runs).

Results go to ``benchmarks/results/top-open.md`` (and ``top-open.json``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import random
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _measure import run_child  # noqa: E402

DATA = HERE / "data" / "top-sets-4-6"
SET7 = HERE.parent.parent / "shared" / "benchmarks" / "top-set7"
OWN_REFERENCE = HERE / "results" / "top-own-reference.json"
OWN_SEED = 36
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def own_instances(folder: Path, set7: Path = SET7, seed: int = OWN_SEED) -> list[Path]:
    """Set 7 with its end point moved, written to ``folder`` as ``o7.*.txt``:
    for each instance (in name order, one random stream), the end is drawn
    uniformly in the customers' bounding box until it lies at least a third
    of the box's diagonal from the start."""
    rng = random.Random(seed)
    out = []
    for source in sorted(set7.glob("p7.*.txt")):
        lines = source.read_text().split("\n")
        head = lines[:3]
        rows = [ln.split() for ln in lines[3:] if ln.strip()]
        xs = [float(r[0]) for r in rows[1:-1]]
        ys = [float(r[1]) for r in rows[1:-1]]
        sx, sy = float(rows[0][0]), float(rows[0][1])
        diag = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
        while True:
            ex, ey = rng.uniform(min(xs), max(xs)), rng.uniform(min(ys), max(ys))
            if math.hypot(ex - sx, ey - sy) >= diag / 3:
                break
        rows[-1] = [f"{ex:.3f}", f"{ey:.3f}", "0"]
        path = folder / source.name.replace("p7.", "o7.")
        path.write_text("\n".join([*head, *("\t".join(r) for r in rows)]) + "\n")
        out.append(path)
    return out


GENERATED = [(2, tmax) for tmax in (40, 50, 60, 70, 80, 90, 100, 110)] + [
    (3, tmax) for tmax in (40, 50, 60, 70, 80)] + [(4, tmax) for tmax in (30, 40, 50, 60)]
"""(drones, Tmax) of the generated instances."""


def generated_instances(folder: Path, seed: int = OWN_SEED) -> list[Path]:
    """Random open instances written to ``folder`` as ``g.M.K.txt`` (one
    random stream): 98 customers uniform in a 30 x 30 square with integer
    scores uniform in 1..40, a start and an end uniform in the square at
    least a third of its diagonal apart, with the drones and Tmax of
    :data:`GENERATED` (a new map for each)."""
    rng = random.Random(seed + 1)
    out = []
    for k, (drones, tmax) in enumerate(GENERATED):
        while True:
            (sx, sy), (ex, ey) = [(rng.uniform(0, 30), rng.uniform(0, 30)) for _ in range(2)]
            if math.hypot(ex - sx, ey - sy) >= math.hypot(30, 30) / 3:
                break
        rows = [[sx, sy, 0]] + [[rng.uniform(0, 30), rng.uniform(0, 30), rng.randint(1, 40)]
                                for _ in range(98)] + [[ex, ey, 0]]
        path = folder / f"g.{drones}.{chr(ord('a') + k)}.txt"
        path.write_text("\n".join([f"n {len(rows)}", f"m {drones}", f"tmax {tmax}",
                                   *(f"{x:.3f}\t{y:.3f}\t{v}" for x, y, v in rows)]) + "\n")
        out.append(path)
    return out


def run(tmp: Path, source: Path, limit: float, seed: int = 0) -> tuple[float, float, bool]:
    """(score, whole-process seconds, check OK) of the default plan."""
    scn = tmp / f"{source.stem}.json"
    subprocess.run([*EARLYBIRD, "convert", "--from", "top", str(source), "-o", str(scn)],
                   check=True, stdout=subprocess.DEVNULL)
    out = tmp / f"{source.stem}-plan.json"
    wall, _, _ = run_child([*EARLYBIRD, "plan", str(scn), "--time-limit", f"{limit:g}",
                            "--seed", str(seed), "-o", str(out)])
    score = float(json.loads(out.read_text())["metrics"]["weighted_coverage"])
    ok = subprocess.run([*EARLYBIRD, "check", str(scn), str(out)],
                        capture_output=True).returncode == 0
    return score, wall, ok


def own(args: argparse.Namespace) -> None:
    """The tuning instances: their reference (``--reference``) or the defaults
    against it."""
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        prefixes = tuple(args.only.split(",")) if args.only else ("o7", "g.")
        sources = [p for p in [*own_instances(tmp), *generated_instances(tmp)]
                   if p.stem.startswith(prefixes)]
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        if args.reference:
            jobs = [(src, seed) for src in sources for seed in seeds]
            for seed in seeds:
                (tmp / f"s{seed}").mkdir()

            def score(job: tuple[Path, int]) -> tuple[str, float]:
                src, seed = job
                return src.stem, run(tmp / f"s{seed}", src, args.time_limit, seed)[0]

            old = json.loads(OWN_REFERENCE.read_text()) if OWN_REFERENCE.exists() else {}
            scores = old.get("scores", {})
            how = "; ".join([*([old["how"]] if "how" in old else []),
                             f"best of plan --time-limit {args.time_limit:g} over seeds "
                             f"{seeds[0]}..{seeds[-1]} on {len(sources)} instances"])
            best: dict[str, float] = {}
            with ThreadPoolExecutor(args.jobs) as pool:  # recorded as they come: an
                for name, value in pool.map(score, jobs):  # interrupted run keeps them
                    best[name] = max(best.get(name, 0.0), value)
                    scores[name] = max(scores.get(name, 0.0), value)
                    OWN_REFERENCE.write_text(json.dumps({
                        "recorded": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                        "how": how, "scores": dict(sorted(scores.items()))}, indent=1) + "\n")
                    print(f"{name}: {value:.0f}", flush=True)
            print(f"{len(best)} references in {OWN_REFERENCE}")
            return
        reference = json.loads(OWN_REFERENCE.read_text())["scores"]
        for seed in seeds:
            (tmp / f"s{seed}").mkdir()

        def compare(job: tuple[Path, int]) -> tuple[str, int, float, float, bool]:
            src, seed = job
            return (src.stem, seed, *run(tmp / f"s{seed}", src, args.time_limit, seed))

        reached, total, rows = 0, 0, []
        with ThreadPoolExecutor(args.jobs) as pool:
            for name, seed, score, wall, ok in pool.map(
                    compare, [(src, seed) for seed in seeds for src in sources]):
                ref = reference.get(name)
                total += 1
                reached += ref is not None and score >= ref - 1e-9
                rows.append({"instance": name, "seed": seed, "score": score,
                             "reference": ref, "wall_s": wall, "check": ok})
                print(f"{name} seed {seed}: {score:.0f} / {ref} "
                      f"{'' if ok else 'CHECK FAILED'} {wall:.1f} s", flush=True)
        print(f"reference reached on {reached} of {total}")
        if args.out:
            Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")


def compare(paths: list[str]) -> list[str]:
    """Lines comparing runs of ``--own --out`` (variants of the code, each run
    from its own worktree): per file, the runs at the best score seen on
    their instance (over every file and the reference), the mean % below it,
    and against the first file the pairs (instance, seed) better and worse."""
    runs = {path: json.loads(Path(path).read_text()) for path in paths}
    best: dict[str, float] = {}
    for rows in runs.values():
        for r in rows:
            best[r["instance"]] = max(best.get(r["instance"], 0.0), r["score"],
                                      r["reference"] or 0.0)
    first = {(r["instance"], r["seed"]): r["score"] for r in runs[paths[0]]}
    lines = ["| runs | at the best seen | mean % below | better / worse than the first "
             "| checks failed |", "| --- | --- | --- | --- | --- |"]
    for path, rows in runs.items():
        hit = sum(r["score"] >= best[r["instance"]] - 1e-9 for r in rows)
        below = sum(100 * (best[r["instance"]] - r["score"]) / best[r["instance"]]
                    for r in rows if best[r["instance"]] > 0) / max(len(rows), 1)
        pairs = [(r["score"], first[(r["instance"], r["seed"])]) for r in rows
                 if (r["instance"], r["seed"]) in first]
        lines.append(f"| {Path(path).name} ({len(rows)}) | {hit} | {below:.3f} | "
                     f"{sum(a > b for a, b in pairs)} / {sum(a < b for a, b in pairs)} | "
                     f"{sum(not r['check'] for r in rows)} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--only", default="",
                    help="prefixes of the instances, comma-separated (p4, p5.3,p6...)")
    ap.add_argument("--own", action="store_true", help="the tuning instances (set 7, end moved)")
    ap.add_argument("--reference", action="store_true",
                    help="with --own: record the best of --seeds runs as their reference")
    ap.add_argument("--seeds", type=int, default=1, help="with --own: seeds per instance")
    ap.add_argument("--first-seed", type=int, default=0, help="with --own: seeds from")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (2 on 2 cores)")
    ap.add_argument("--out", default="", help="with --own: the runs as JSON to this file")
    ap.add_argument("--compare", nargs="+", metavar="RUNS.json",
                    help="compare files written by --own --out (the first is the baseline)")
    args = ap.parse_args()
    if args.compare:
        print("\n".join(compare(args.compare)))
        return
    if args.own:
        own(args)
        return
    best = {r["instance"]: float(r["best_known"])
            for r in csv.DictReader((DATA / "best_known.csv").open())}
    names = [n for n in sorted(best) if n.startswith(tuple(args.only.split(",")))]
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        with ThreadPoolExecutor(args.jobs) as pool:
            done = pool.map(lambda name: run(tmp, DATA / f"{name}.txt", args.time_limit),
                            names)
            for name, (score, wall, ok) in zip(names, done, strict=True):
                rows.append({"instance": name, "best_known": best[name], "score": score,
                             "wall_s": wall, "check": ok})
                gap = 100 * (best[name] - score) / best[name]
                print(f"{name}: {score:.0f} / {best[name]:.0f} ({gap:.2f} % below), "
                      f"{wall:.1f} s, {'OK' if ok else 'CHECK FAILED'}", flush=True)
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
             f"`check`; {args.jobs} at once. Best known: "
             "`benchmarks/data/top-sets-4-6/best_known.csv`.", "",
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
