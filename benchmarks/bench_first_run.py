#!/usr/bin/env python3
"""The first plan after a plain ``pip install .`` against the second (issue #14,
item 15; issue #32, item 23: every kind of plan).

A fresh virtual environment, ``pip install .`` of a clean copy of the
project (its wheel build compiles the ils kernels: ``setup.py``), then, each
twice, whole-process wall times and W: the default plan of
``examples/paper-650.json``; the same in a 6 m/s wind with a 2 m/s forecast
error and an airspeed limit, ``--time-limit 10``; and the field guide's map
(launch points, sites, a search area, a no-fly zone, a wind forecast),
``--time-limit 10``.
Then the same with the installed package made read-only (numba then caches
in the user's cache folder: ``earlybird/engines/numba_cache.py``), run as an
unprivileged user when this runs as root (root writes anywhere).
Target: the first run at most 3 s slower than the second, no compile
notice on stderr, and (with a time limit) the same W within 1 %.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "first-run.md"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        src = tmp / "src-copy"
        src.mkdir()
        for item in ("src", "pyproject.toml", "setup.py", "README.md"):
            (shutil.copytree if (REPO / item).is_dir() else shutil.copy2)(REPO / item,
                                                                          src / item)
        for cache in src.rglob("__pycache__"):
            shutil.rmtree(cache)
        subprocess.run([sys.executable, "-m", "venv", str(tmp / "venv")], check=True)
        pip = [str(tmp / "venv" / "bin" / "python"), "-m", "pip", "install", "-q"]
        started = time.perf_counter()
        subprocess.run([*pip, "-r", str(REPO / "requirements.lock")], check=True)
        deps = time.perf_counter() - started
        started = time.perf_counter()
        subprocess.run([*pip, "--no-deps", str(src)], check=True)
        install = time.perf_counter() - started
        runs = {"writable": _runs(tmp, "w", [], os.environ)}
        # Read-only: the package folder cannot be written, a fresh user cache folder.
        package = next((tmp / "venv").rglob("site-packages/earlybird"))
        for path in [package, *package.rglob("*")]:
            path.chmod(path.stat().st_mode & ~0o222)
        home = tmp / "home"
        home.mkdir()
        env = {**os.environ, "HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache")}
        env.pop("NUMBA_CACHE_DIR", None)
        prefix = []
        if os.geteuid() == 0:
            prefix = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
            tmp.chmod(0o755)
            os.chown(home, 65534, 65534)
        runs["read-only"] = _runs(tmp, "r", prefix, env)
    lines = ["# The first plan after `pip install .`", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_first_run.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}: a fresh venv, the locked dependencies "
             f"({deps:.0f} s), then `pip install --no-deps .` of a clean copy ({install:.0f} s, "
             "its wheel build compiles the ils kernels), then each kind of plan twice "
             "(module docstring); then the same with the installed package read-only, by "
             "an unprivileged user with an empty cache folder.", "",
             "| package folder | plan | run | whole-process wall (s) | W | compiled kernels |",
             "| --- | --- | --- | --- | --- | --- |"]
    for mode, kinds in runs.items():
        for kind, pair in kinds.items():
            for k, (wall, compiled, w) in enumerate(pair, start=1):
                lines.append(f"| {mode} | {kind} | {k} | {wall:.2f} | {w:.6g} | "
                             f"{'yes' if compiled else 'no'} |")
    lines.append("")
    for mode, kinds in runs.items():
        for kind, pair in kinds.items():
            lines.append(f"{mode}, {kind}: first run minus second "
                         f"{pair[0][0] - pair[1][0]:+.2f} s (target <= 3 s), W "
                         f"{pair[0][2]:.6g} against {pair[1][2]:.6g}.")
    lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


KINDS = {
    "still air": ["examples/paper-650.json"],
    "wind": ["WIND", "--time-limit", "10"],
    "field guide": ["examples/field-area.geojson", "--settings",
                    "examples/field-settings.toml", "--time-limit", "10"],
}


def _runs(tmp: Path, tag: str, prefix: list[str], env: dict
          ) -> dict[str, list[tuple[float, bool, float]]]:
    """Each kind of plan twice: (whole-process wall, compiled kernels, W)."""
    import json

    out = tmp / f"out-{tag}"
    out.mkdir()
    out.chmod(0o777)
    windy = tmp / "paper-650-wind.json"
    if not windy.exists():
        data = json.loads((REPO / "examples" / "paper-650.json").read_text())
        from earlybird.model.wind import RoundWind, WindVector

        data["wind"] = RoundWind(WindVector(6.0, 250.0)).spread(2.0).to_dict()
        for drone in data["drones"]:
            drone["max_airspeed_mps"] = 16.0
        windy.write_text(json.dumps(data))
        windy.chmod(0o644)
    runs: dict[str, list[tuple[float, bool, float]]] = {}
    for kind, argv in KINDS.items():
        argv = [str(windy) if a == "WIND" else str(REPO / a) if a.startswith("examples/")
                else a for a in argv]
        for k in range(2):
            plan = out / f"{kind.replace(' ', '-')}-{k}.json"
            started = time.perf_counter()
            proc = subprocess.run([*prefix, str(tmp / "venv" / "bin" / "earlybird"), "plan",
                                   argv[0], *argv[1:], "-o", str(plan)],
                                  capture_output=True, text=True, env=env)
            if proc.returncode:
                raise SystemExit(f"plan failed ({proc.returncode}): {proc.stderr.strip()}")
            w = json.loads(plan.read_text())["metrics"]["weighted_coverage"]
            runs.setdefault(kind, []).append((time.perf_counter() - started,
                                              "compil" in proc.stderr, float(w)))
    return runs


if __name__ == "__main__":
    main()
