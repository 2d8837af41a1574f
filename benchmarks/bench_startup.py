#!/usr/bin/env python3
"""Whole-process time of the default plan beside PyVRP, idle and under load (issue #14).

On the bundled ``examples/paper-650.json`` (seeds 1-3), in one run:

1. ``earlybird plan`` with the defaults (``ils``) and
   ``shared/peers/pyvrp_rounds.py --time-per-round 5``, whole-process wall
   times and their ratio, with the machine idle;
2. the same while another CPU-bound process runs (a busy loop on one core);
3. where a default plan's time goes: interpreter and imports (``-X
   importtime`` of ``plan``, ``check`` and ``generate``), and the solver's
   own phases;
4. short commands (issue 24, item 15): ``replan`` (ils and gap), ``plan -a
   gap``, ``plan -a tctpa``, ``check`` and ``export`` on paper-650, whole
   processes, beside the tree the issue was filed on (commit 7102e5d, in a
   temporary git worktree, the same interpreter and numba), alternating
   fresh processes, medians of ``--repeat`` runs; and where the current
   tree's ``replan`` spends its time (interpreter, imports, numba's import
   and target set-up, the command, the exit), with the exit measured both
   ways and the sources compiled at start against loaded from bytecode.

The numba kernels are compiled (and cached) by a warm-up run first; both
trees' sources are byte-compiled (``compileall``, as ``make`` does), so that
the comparison holds on machines with ``PYTHONDONTWRITEBYTECODE`` set.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PEER = REPO.parent / "shared" / "peers" / "pyvrp_rounds.py"
EXAMPLE = REPO / "examples" / "paper-650.json"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]
REFERENCE = "7102e5d"  # main when issue 24 was filed
PHASE_NAMES = ("interpreter", "imports", "numba import", "numba set-up", "command", "exit")

# The current tree's replan, phase by phase: wall-clock stamps (time.time(),
# comparable with the parent's) printed as JSON on stderr's last line.
PHASES = r"""
import json, sys, time
stamps = {"python": time.time()}
import numpy
import earlybird.cli
stamps["imports"] = time.time()
import numba
stamps["numba import"] = time.time()
from numba.core.registry import cpu_target
cpu_target.target_context.refresh()
stamps["numba set-up"] = time.time()
fast = sys.argv[1] == "fast"
sys.argv = ["earlybird", *sys.argv[2:]]
code = earlybird.cli.main()
stamps["command"] = time.time()
print(json.dumps(stamps), file=sys.stderr, flush=True)
if fast:
    import atexit, os
    atexit._run_exitfuncs()
    sys.stdout.flush()
    os._exit(code)
sys.exit(code)
"""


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


def _wall(cmd: list[str], env: dict[str, str] | None = None) -> float:
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()}")
    return wall


def _short_commands(tmp: Path, repeat: int) -> list[str]:
    """Short commands beside the reference tree, and the current replan's phases."""
    ref = tmp / "reference"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(ref), REFERENCE],
                   check=True, capture_output=True)
    try:
        return _short_commands_in(tmp, ref, repeat)
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(ref)],
                       check=False, capture_output=True)


def _short_commands_in(tmp: Path, ref: Path, repeat: int) -> list[str]:
    trees = {"reference": ref / "src", "current": REPO / "src"}
    for src in trees.values():
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True,
                       capture_output=True)
    plan = tmp / "short-plan.json"
    events = tmp / "events.json"
    run_child([*EARLYBIRD, "plan", str(EXAMPLE), "-o", str(plan)])
    events.write_text(json.dumps({"format": "earlybird.events/1", "after_round": 1,
                                  "events": [{"type": "drone_lost", "drone": "u2"}]}))
    commands = {
        "replan (ils)": ["replan", str(EXAMPLE), str(plan), str(events), "-o",
                         str(tmp / "r.json"), "--scenario-out", str(tmp / "rs.json")],
        "replan -a gap": ["replan", str(EXAMPLE), str(plan), str(events), "-a", "gap", "-o",
                          str(tmp / "rg.json"), "--scenario-out", str(tmp / "rgs.json")],
        "plan -a gap": ["plan", str(EXAMPLE), "-a", "gap", "-o", str(tmp / "g.json")],
        "plan -a tctpa": ["plan", str(EXAMPLE), "-a", "tctpa", "-o", str(tmp / "t.json")],
        "check": ["check", str(EXAMPLE), str(plan)],
        "export --format wpl": ["export", str(EXAMPLE), str(plan), "--format", "wpl",
                                "--origin", "13.4,52.5", "-o", str(tmp / "wpl")],
    }
    envs = {name: {**os.environ, "PYTHONPATH": str(src)} for name, src in trees.items()}
    for name in trees:  # warm-up: each tree's kernels compiled into its own cache
        for argv in commands.values():
            _wall([*EARLYBIRD, *argv], envs[name])
    walls: dict[tuple[str, str], list[float]] = {}
    for _ in range(repeat):
        for label, argv in commands.items():
            for name in trees:
                walls.setdefault((label, name), []).append(_wall([*EARLYBIRD, *argv],
                                                                 envs[name]))
    lines = [f"## Short commands beside the issue-24 tree ({REFERENCE})", "",
             f"Whole-process wall times on paper-650, median of {repeat} runs each, the two "
             "trees alternating (the replan's events: u2 lost after round 1).", "",
             f"| command | {REFERENCE} (s) | current (s) | ratio |", "| --- | --- | --- | --- |"]
    for label in commands:
        old = statistics.median(walls[(label, "reference")])
        new = statistics.median(walls[(label, "current")])
        lines.append(f"| `{label}` | {old:.2f} | {new:.2f} | {new / old:.2f} |")
    lines += ["", *_phases(tmp, commands["replan (ils)"], repeat)]
    return lines


def _phases(tmp: Path, argv: list[str], repeat: int) -> list[str]:
    """The current replan phase by phase: exiting fast and the usual way, and with
    earlybird's own sources compiled at start (no bytecode, as under
    ``PYTHONDONTWRITEBYTECODE`` without ``make``'s compileall)."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    runs: dict[str, list[dict[str, float]]] = {}
    cases = (("bytecode, fast exit", "fast", False), ("bytecode, usual exit", "usual", False),
             ("earlybird compiled at start, fast exit", "fast", True))
    for _ in range(repeat):
        for label, mode, no_bytecode in cases:
            with _bytecode_moved(REPO / "src", tmp / "bytecode", no_bytecode):
                launched = time.time()
                done = subprocess.run([sys.executable, "-c", PHASES, mode, *argv],
                                      capture_output=True, text=True, env=env, check=True)
                ended = time.time()
            stamps = json.loads(done.stderr.strip().splitlines()[-1])
            marks = [launched, *stamps.values(), ended]
            row = dict(zip(PHASE_NAMES, np.diff(marks), strict=True))
            row["total"] = ended - launched
            runs.setdefault(label, []).append(row)
    names = [*PHASE_NAMES, "total"]
    lines = ["Where the current `replan (ils)` spends its time (s, medians; `imports` is "
             "numpy and the command line, `numba set-up` the target context its cached "
             "kernels need, `command` reading, planning and writing):", "",
             "| run | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
    for label, rows in runs.items():
        lines.append(f"| {label} | " + " | ".join(
            f"{statistics.median(r[n] for r in rows):.3f}" for n in names) + " |")
    return lines + [""]


@contextlib.contextmanager
def _bytecode_moved(src: Path, aside: Path, move: bool) -> Iterator[None]:
    """With ``move``, the tree's ``.pyc`` files set aside for the block (numba's cache,
    in the same folders, stays)."""
    moved: list[tuple[Path, Path]] = []
    try:
        if move:
            for pyc in src.rglob("*.pyc"):
                target = aside / pyc.relative_to(src)
                target.parent.mkdir(parents=True, exist_ok=True)
                pyc.rename(target)
                moved.append((target, pyc))
        yield
    finally:
        for target, pyc in moved:
            target.rename(pyc)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "startup.md"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=5, help="runs per short command and tree")
    ap.add_argument("--parts", default="peer,short",
                    help="comma-separated: peer (beside PyVRP, imports), short (issue 24)")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    lines = ["# Start-up and load: the default plan beside PyVRP, short commands", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_startup.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}. `examples/paper-650.json`, whole-process "
             "wall times, `earlybird plan` with the defaults (ils) beside "
             "`pyvrp_rounds.py --time-per-round 5`.", ""]
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        if "short" in parts:
            lines += _short_commands(tmp, args.repeat)
        if "peer" in parts:
            lines += _peer(tmp, args.seeds)
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


def _peer(tmp: Path, seeds: int) -> list[str]:
    """Parts 1-3: the default plan beside PyVRP, idle and loaded; imports per command."""
    lines: list[str] = []
    run_child([*EARLYBIRD, "plan", str(EXAMPLE), "-o", str(tmp / "warm.json")])
    lines += _table("Idle machine", _runs(tmp, seeds))
    stop = multiprocessing.Event()
    hog = multiprocessing.Process(target=_busy, args=(stop,), daemon=True)
    hog.start()
    try:
        lines += _table("With one CPU-bound process running", _runs(tmp, seeds))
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
    return lines + [""]


if __name__ == "__main__":
    main()
