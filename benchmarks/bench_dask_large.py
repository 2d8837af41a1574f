#!/usr/bin/env python3
"""The planner as a Dask task on a map of 100,000 points (issue 34, part 5).

A study of many large maps runs one plan per task; what a cluster needs to
know is the memory each worker must have and how long a task holds it.
This starts a local Dask cluster (the ``dask`` extra: dask.distributed) of
one worker process with one thread, converts ``flood-10km-nozones`` (97,844
points, 30 drones, a 6 m/s wind with a 2 m/s error; ``scale_maps.py``) and
submits ``plan --time-limit T`` as a task: the worker reads the scenario
file, plans, checks and returns the plan's numbers and its own peak
resident memory (``getrusage``), beside the scheduler's view of the
worker's memory while the task runs.

Results go to ``benchmarks/results/dask-large.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from scale_maps import write  # noqa: E402

REPO = HERE.parent


def plan_task(path: str, time_limit: float) -> dict:
    """One map planned on a worker: the plan's numbers and the worker's peak RSS."""
    import resource

    from earlybird.check import check_plan
    from earlybird.io.formats import read_scenario
    from earlybird.operations.planning import plan_mission

    started = time.perf_counter()
    scenario = read_scenario(path)
    result = plan_mission(scenario, "ils", time_limit=time_limit)
    report = check_plan(scenario, result.plan)
    return {"seconds": time.perf_counter() - started, "targets": scenario.num_targets,
            "ac": result.plan.metrics.accumulative_coverage, "ok": report.ok,
            "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--memory-limit", default="8GiB", help="the worker's Dask memory limit")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks/results/dask-large.md")
    a = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    with tempfile.TemporaryDirectory() as tmp:
        geo, conf = write("flood-10km", Path(tmp), zones=False)
        scenario = Path(tmp) / "map.json"
        subprocess.run([sys.executable, "-m", "earlybird.cli", "convert", "--from", "geojson",
                        str(geo), "--settings", str(conf), "-o", str(scenario)], check=True)
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                          memory_limit=a.memory_limit, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            seen: list[float] = []
            done = threading.Event()

            def watch() -> None:  # the scheduler's view of the worker's memory
                while not done.is_set():
                    for w in client.scheduler_info()["workers"].values():
                        seen.append(w["metrics"]["memory"] / 2**20)
                    time.sleep(2.0)

            watcher = threading.Thread(target=watch, daemon=True)
            watcher.start()
            started = time.perf_counter()
            out = client.submit(plan_task, str(scenario), a.time_limit, pure=False).result()
            wall = time.perf_counter() - started
            done.set()
            watcher.join()
    lines = ["# The planner as a Dask task on 100,000 points", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_dask_large.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}: a local Dask cluster of one worker process "
             f"(one thread, memory limit {a.memory_limit}), `flood-10km-nozones` "
             f"({out['targets']:,} points, 30 drones, a 6 m/s wind with a 2 m/s error), "
             f"`ils` with a time limit of {a.time_limit:g} s.", "",
             f"- task: {out['seconds']:.1f} s on the worker ({wall:.1f} s from submit to "
             f"result), plan check {'OK' if out['ok'] else 'FAILED'}, AC {out['ac']:.0f};",
             f"- the worker's peak resident memory: {out['peak_mib']:.0f} MiB "
             f"({out['peak_mib'] / out['targets'] * 1000:.1f} MiB per 1,000 points), the "
             f"scheduler's highest reading {max(seen, default=float('nan')):.0f} MiB;",
             "- so a study of many such maps needs a worker of that much memory per plan "
             "running at once (one thread per worker: the search is single-threaded), "
             "and `experiment run --dask` spreads one plan per task."]
    a.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
