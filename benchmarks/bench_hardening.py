#!/usr/bin/env python3
"""Big inputs, time limits and Ctrl-C (issue #32, items 11-17): whole processes.

Each case is run on this tree and, with ``--old PATH`` (a checkout of an
earlier commit, e.g. ``git worktree add /tmp/old dd52a7c``), on that tree
too, in the same run and with the same interpreter (``PYTHONPATH``): wall
seconds, the child's peak RSS, its exit code and the first line of its
stderr. A case that runs past ``--timeout`` is stopped and reported as
such. Cases:

- ``tctpa``: ``plan -a tctpa --time-limit 5`` on 11,000 targets;
- ``raster``: ``areas --priority`` with a sparse tiled 40000 x 40000 float32
  GeoTIFF (the old tree took 20 GB here: it runs only with ``--old-raster``);
- ``zones``: Ctrl-C 5 s into ``plan`` of 3,000 targets and 500 zones: the
  seconds from the signal to the exit;
- ``bound``: ``bound --time-limit 10`` on 8,888 points, 10 drones;
- ``opt``: ``plan -a opt --time-limit 20`` on 200,000 targets;
- ``zeros``: ``calibrate`` of a 200 MB file of zeros named ``.tlog``;
- ``window``: ``calibrate --window 1e-4`` on a 20-minute log.

Results go to ``benchmarks/results/hardening.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _child(cmd: list[str], tree: Path, timeout: float, interrupt_after: float | None = None
           ) -> dict:
    """Run ``cmd`` with ``tree``'s sources first on the path: wall, peak RSS (MiB),
    exit code, stderr's first line, and with ``interrupt_after`` the seconds from
    the SIGINT to the exit."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    with tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "earlybird.cli", *cmd],
                                stdout=subprocess.DEVNULL, stderr=err, env=env, text=True)
        signalled = None
        deadline = start + timeout
        status = usage = None
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                ended = time.perf_counter()
                break
            now = time.perf_counter()
            if interrupt_after is not None and signalled is None and now - start >= interrupt_after:
                proc.send_signal(signal.SIGINT)
                signalled = now
            if now > deadline:
                proc.kill()
                _, status, usage = os.wait4(proc.pid, 0)
                return {"wall": None, "rss": usage.ru_maxrss / 1024, "code": "timeout",
                        "err": f"stopped after {timeout:.0f} s"}
            time.sleep(0.02)
        wall = ended - start
        err.seek(0)
        first = err.read().strip().splitlines()
    out = {"wall": wall, "rss": usage.ru_maxrss / 1024,
           "code": os.waitstatus_to_exitcode(status), "err": first[-1] if first else ""}
    if signalled is not None:
        out["after_signal"] = ended - signalled
    return out


def _inputs(tmp: Path) -> dict[str, list[str]]:
    """The cases' command lines, their inputs made in ``tmp``."""
    def gen(name: str, *args: str) -> Path:
        path = tmp / f"{name}.json"
        subprocess.run([sys.executable, "-m", "earlybird.cli", "generate", *args, "-o",
                        str(path)], check=True, stdout=subprocess.DEVNULL)
        return path

    t11 = gen("t11k", "--targets", "11000", "--drones", "5")
    zones = gen("zones", "--targets", "3000", "--no-fly", "500", "--side-m", "6000")
    area = gen("area", "--targets", "8888", "--drones", "10", "--side-m", "3000",
               "--hover-s", "0")
    t200 = gen("t200k", "--targets", "200000", "--drones", "5", "--side-m", "20000")
    subprocess.run([sys.executable, "-m", "earlybird.cli", "plan", str(area), "-o",
                    str(tmp / "area-plan.json"), "--time-limit", "20"], check=True,
                   stdout=subprocess.DEVNULL)
    # a sparse, tiled 40000 x 40000 float32 probability map and areas over it
    import numpy as np
    import rasterio
    from rasterio.transform import from_origin
    from rasterio.windows import Window

    with rasterio.open(tmp / "big.tif", "w", driver="GTiff", height=40000, width=40000,
                       count=1, dtype="float32", crs="EPSG:4326",
                       transform=from_origin(8.34, 47.57, 1e-5, 1e-5), tiled=True,
                       blockxsize=512, blockysize=512, compress="deflate",
                       sparse_ok=True) as dst:
        dst.write(np.full((512, 512), 3.0, dtype="float32"), 1, window=Window(20000, 20000,
                                                                              512, 512))
    scenario = json.loads((REPO / "examples" / "paper-650.json").read_text())
    scenario["geo"] = {"projection": "aeqd", "lon_0": 8.54, "lat_0": 47.37}
    scenario["areas"] = [{"id": "a", "polygon": [[-300, -200], [300, -200], [300, 200],
                                                 [-300, 200]], "value": 10.0,
                          "footprint_m": 40.0}]
    (tmp / "areas.json").write_text(json.dumps(scenario))
    (tmp / "zeros.tlog").write_bytes(bytes(200_000_000))
    sys.path.insert(0, str(REPO))
    from earlybird.io.flightlogs import write_tlog
    from tests.operations.test_logs import _linear_power, _survey

    t, xy, v, p, air = _survey(0, 20, _linear_power(180.0, 25.0))
    write_tlog(tmp / "survey.tlog", t, xy, v, power_w=p, armed=air)
    return {
        "tctpa": ["plan", str(t11), "-a", "tctpa", "--time-limit", "5", "-o",
                  str(tmp / "o.json")],
        "raster": ["areas", str(tmp / "areas.json"), "--priority", str(tmp / "big.tif"), "-o",
                   str(tmp / "o.json")],
        "zones": ["plan", str(zones), "-o", str(tmp / "o.json")],
        "bound": ["bound", str(area), str(tmp / "area-plan.json"), "--time-limit", "10"],
        "opt": ["plan", str(t200), "-a", "opt", "--time-limit", "20", "-o", str(tmp / "o.json")],
        "zeros": ["calibrate", str(tmp / "zeros.tlog")],
        "window": ["calibrate", str(tmp / "survey.tlog"), "--window", "1e-4"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, help="a checkout of an earlier commit to compare with")
    ap.add_argument("--old-raster", action="store_true",
                    help="also run the raster case on the old tree (20 GB there)")
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--cases", default="tctpa,raster,zones,bound,opt,zeros,window")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "hardening.md"))
    args = ap.parse_args()
    rows = []
    old_name = ""
    if args.old:
        old_name = subprocess.run(["git", "-C", str(args.old), "rev-parse", "--short", "HEAD"],
                                  capture_output=True, text=True).stdout.strip() or "old"
    with tempfile.TemporaryDirectory() as name:
        commands = _inputs(Path(name))
        for case in args.cases.split(","):
            trees = [("this tree", REPO)]
            if args.old and (case != "raster" or args.old_raster):
                trees.append((old_name, args.old))
            for label, tree in trees:
                result = _child(commands[case], tree, args.timeout,
                                interrupt_after=5.0 if case == "zones" else None)
                rows.append((case, label, result))
                print(case, label, result, flush=True)
    lines = ["# Big inputs, time limits and Ctrl-C", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_hardening.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}: whole processes, this tree and "
             + (f"commit `{old_name}` in the same run" if args.old else "no other")
             + f"; a case past {args.timeout:.0f} s is stopped (module docstring).", "",
             "| case | tree | wall (s) | after Ctrl-C (s) | peak RSS (MiB) | exit | stderr |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for case, label, r in rows:
        wall = "-" if r["wall"] is None else f"{r['wall']:.2f}"
        after = f"{r['after_signal']:.2f}" if "after_signal" in r else "-"
        err = r["err"].replace("|", "/")[:140]
        lines.append(f"| {case} | {label} | {wall} | {after} | {r['rss']:.0f} | {r['code']} | "
                     f"{err} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
