#!/usr/bin/env python3
"""Whole-process time of the default plan beside PyVRP, idle and under load (issue #14).

On the bundled ``examples/paper-650.json`` (seeds 1-3), in one run:

1. ``earlybird plan`` with the defaults (``ils``) and
   ``shared/peers/pyvrp_rounds.py --time-per-round 5``, whole-process wall
   times and their ratio, with the machine idle;
2. the same while another CPU-bound process runs (a busy loop on one core);
3. where a default plan's time goes: interpreter and imports (``-X
   importtime`` of ``plan``, ``check`` and ``generate``), and the solver's
   own phases.

The numba kernels are compiled (and cached) by a warm-up run first.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PEER = REPO.parent / "shared" / "peers" / "pyvrp_rounds.py"
EXAMPLE = REPO / "examples" / "paper-650.json"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def _busy(stop: multiprocessing.synchronize.Event) -> None:  # type: ignore[name-defined]
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x += 1


def _runs(tmp: Path, seeds: int) -> list[tuple[int, float, float, float, float]]:
    rows = []
    for seed in range(1, seeds + 1):
        eb_out, vrp_out = tmp / f"eb{seed}.json", tmp / f"vrp{seed}.json"
        eb_wall, _, _ = run_child([*EARLYBIRD, "plan", str(EXAMPLE), "--seed", str(seed),
                                   "-o", str(eb_out)])
        vrp_wall, _, _ = run_child([sys.executable, str(PEER), str(EXAMPLE),
                                    "--time-per-round", "5", "--seed", str(seed), "-o",
                                    str(vrp_out)])
        eb_w = json.loads(eb_out.read_text())["metrics"]["accumulative_coverage"]
        vrp_w = json.loads(vrp_out.read_text())["metrics"]["accumulative_coverage"]
        rows.append((seed, eb_wall, vrp_wall, eb_w, vrp_w))
        print(f"seed {seed}: earlybird {eb_wall:.2f} s (AC {eb_w}), PyVRP {vrp_wall:.2f} s "
              f"(AC {vrp_w})", flush=True)
    return rows


def _table(title: str, rows: list[tuple[int, float, float, float, float]]) -> list[str]:
    lines = [f"## {title}", "", "| seed | earlybird wall (s) | AC | PyVRP 5 s wall (s) | AC | "
             "time ratio |", "| --- | --- | --- | --- | --- | --- |"]
    for seed, eb, vrp, eb_w, vrp_w in rows:
        lines.append(f"| {seed} | {eb:.2f} | {eb_w} | {vrp:.2f} | {vrp_w} | {eb / vrp:.3f} |")
    mean = sum(r[1] for r in rows) / sum(r[2] for r in rows)
    return lines + ["", f"Mean time ratio (total earlybird / total PyVRP): {mean:.3f}.", ""]


def _imports(argv: list[str]) -> tuple[float, list[tuple[str, float]]]:
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "earlybird.cli", *argv],
                          capture_output=True, text=True)
    rows = [m for m in (re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
                        for line in proc.stderr.splitlines()) if m]
    level = min(len(m.group(3)) for m in rows)  # top-level imports have the least indent
    top = [(m.group(4), int(m.group(2)) / 1e6) for m in rows if len(m.group(3)) == level]
    return sum(t for _, t in top), sorted(top, key=lambda t: -t[1])[:6]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "startup.md"))
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    lines = ["# Start-up and load: the default plan beside PyVRP", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_startup.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}. `examples/paper-650.json`, whole-process "
             "wall times, `earlybird plan` with the defaults (ils) beside "
             "`pyvrp_rounds.py --time-per-round 5`.", ""]
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        run_child([*EARLYBIRD, "plan", str(EXAMPLE), "-o", str(tmp / "warm.json")])
        lines += _table("Idle machine", _runs(tmp, args.seeds))
        stop = multiprocessing.Event()
        hog = multiprocessing.Process(target=_busy, args=(stop,), daemon=True)
        hog.start()
        try:
            lines += _table("With one CPU-bound process running", _runs(tmp, args.seeds))
        finally:
            stop.set()
            hog.join(5)
        out = run_child([*EARLYBIRD, "plan", str(EXAMPLE), "-o", str(tmp / "p.json")])[2]
        phases = next(line for line in out.splitlines() if line.strip().startswith("time "))
        lines += ["## Where the time goes", "", f"Solver phases of one default plan: "
                  f"`{phases.strip()[5:].strip()}`.", "",
                  "| command | imports (s) | largest top-level imports |", "| --- | --- | --- |"]
        for argv in (["plan", str(EXAMPLE), "-o", str(tmp / "i.json")],
                     ["check", str(EXAMPLE), str(tmp / "p.json")],
                     ["generate", "--targets", "10", "-o", str(tmp / "g.json")]):
            total, top = _imports(argv)
            lines.append(f"| `{argv[0]}` | {total:.3f} | "
                         + ", ".join(f"{n} {t:.3f}" for n, t in top) + " |")
    lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
