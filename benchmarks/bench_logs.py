#!/usr/bin/env python3
"""Flight logs (issue 23): ``calibrate`` on a 20-minute log and ``events
--from-log`` on five 30-minute logs, as whole processes (targets: <= 5 s each).

The logs are MAVLink telemetry logs written with pymavlink's encoder
(``earlybird.io.flightlogs.write_tlog``) at 10 Hz: HEARTBEAT, SYS_STATUS,
BATTERY_STATUS, LOCAL_POSITION_NED and WIND, as a ground station records
them. Results go to ``benchmarks/results/logs.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]


def _survey(seed: int, minutes: float, hz: int = 10):
    rng = np.random.default_rng(seed)
    n = int(minutes * 60 * hz)
    t = np.arange(n) / hz
    v = np.zeros((n, 2))
    k = 0
    while k < n:
        run = int(rng.uniform(15, 40) * hz)
        heading, speed = rng.uniform(0, 2 * np.pi), rng.uniform(4, 14)
        v[k:k + run] = speed * np.array([np.cos(heading), np.sin(heading)])
        k += run + int(rng.uniform(5, 20) * hz)
    v[: 10 * hz] = v[-10 * hz:] = 0.0  # 10 s on the ground at each end
    armed = np.ones(n, dtype=bool)
    armed[: 10 * hz] = armed[-10 * hz:] = False
    xy = np.cumsum(v / hz, axis=0)
    speed = np.hypot(*v.T)
    power = np.where(speed < 1, 180.0, 25.0 * speed) * (1 + 0.02 * rng.standard_normal(n))
    return t, xy, v, np.where(armed, power, 0.0), armed


def main() -> None:
    from earlybird.io.flightlogs import write_tlog

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/logs.md"))
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        t, xy, v, p, armed = _survey(0, 20)
        write_tlog(tmp / "twenty.tlog", t, xy, v, power_w=p, armed=armed, wind=(2.0, -1.0))
        wall, rss, _ = run_child([*EARLYBIRD, "calibrate", str(tmp / "twenty.tlog"), "-o",
                                  str(tmp / "profile.json")])
        profile = json.loads((tmp / "profile.json").read_text())["linear"]
        rows.append(("calibrate, one 20-minute log", wall, rss,
                     f"hover_cost {profile['hover_cost']:.5f} Wh/s (true 0.05000), "
                     f"distance_cost {profile['distance_cost']:.6f} Wh/m (true 0.006944)"))
        print(rows[-1], flush=True)
        scenario = tmp / "s.json"
        subprocess.run([*EARLYBIRD, "generate", "--targets", "200", "--seed", "1", "-o",
                        str(scenario)], check=True, capture_output=True)
        plan = tmp / "p.json"
        subprocess.run([*EARLYBIRD, "plan", str(scenario), "-a", "gap", "-o", str(plan)],
                       check=True, capture_output=True)
        logs = []
        for u in range(5):
            t, xy, v, p, armed = _survey(10 + u, 30)
            path = tmp / f"u{u + 1}.tlog"
            write_tlog(path, t, xy, v, power_w=p, armed=armed, system_id=u + 1)
            logs.append(str(path))
        size = sum(Path(p).stat().st_size for p in logs) / 2**20
        wall, rss, _ = run_child([*EARLYBIRD, "events", str(scenario), str(plan), "--round", "1",
                                  "--from-log", *logs, "-o", str(tmp / "events.json")])
        doc = json.loads((tmp / "events.json").read_text())
        rows.append((f"events --from-log, five 30-minute logs ({size:.0f} MiB)", wall, rss,
                     f"{len(doc['events'])} events"))
        print(rows[-1], flush=True)
    lines = ["# Flight logs", "",
             f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
             f"`benchmarks/bench_logs.py` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}: whole processes, MAVLink telemetry logs "
             "at 10 Hz written with pymavlink's encoder. Target: <= 5 s each.", "",
             "| run | wall (s) | peak RSS (MiB) | result |", "| --- | --- | --- | --- |",
             *(f"| {name} | {wall:.2f} | {rss:.0f} | {what} |" for name, wall, rss, what in rows),
             ""]
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
