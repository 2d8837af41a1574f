#!/usr/bin/env python3
"""The first plan after a plain ``pip install .`` against the second (issue #14, item 15).

A fresh virtual environment, ``pip install .`` of a clean copy of the
project (its wheel build compiles the ils kernels: ``setup.py``), then the
default plan of ``examples/paper-650.json`` twice, whole-process wall times.
Target: the first run at most 3 s slower than the second, and no compile
notice on stderr.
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
        runs = []
        for k in range(2):
            started = time.perf_counter()
            proc = subprocess.run([str(tmp / "venv" / "bin" / "earlybird"), "plan",
                                   str(REPO / "examples" / "paper-650.json"), "-o",
                                   str(tmp / f"p{k}.json")], capture_output=True, text=True,
                                  check=True)
            runs.append((time.perf_counter() - started, "compiling" in proc.stderr))
    lines = ["# The first plan after `pip install .`", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_first_run.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}: a fresh venv, the locked dependencies "
             f"({deps:.0f} s), then `pip install --no-deps .` of a clean copy ({install:.0f} s, "
             "its wheel build compiles the ils kernels), then the default plan of "
             "`examples/paper-650.json` twice.", "",
             "| run | whole-process wall (s) | compiled kernels |", "| --- | --- | --- |"]
    for k, (wall, compiled) in enumerate(runs, start=1):
        lines.append(f"| {k} | {wall:.2f} | {'yes' if compiled else 'no'} |")
    lines += ["", f"First run minus second: {runs[0][0] - runs[1][0]:+.2f} s (target <= 3 s).",
              ""]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
