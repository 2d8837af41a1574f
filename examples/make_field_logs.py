#!/usr/bin/env python3
"""Write the sample round-1 logs of docs/field-guide.md (``examples/field-logs/``).

The guide's commands, run as it gives them (convert, then the plan with a
fixed number of iterations, which gives the same plan on every machine),
then each team's round-1 flight of that plan written as a ground station
records it (MAVLink telemetry, pymavlink's encoder, 1 sample a second):
team-2 turns back after its first two sites, and the drones' wind estimate
is 5.8 m/s from 59 deg where the forecast said 6 m/s from 250. Power is
the rotary-wing model's at the airspeed (``earlybird.io.flightlogs.simulate_flight``).
``tests/test_field_guide.py`` checks that these logs still match the plan.

    python examples/make_field_logs.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
WIND = (-5.0, -3.0)  # the air's (east, north) velocity: 5.8 m/s from 59 deg
PLAN = ["--iterations", "200000", "--restarts", "4"]  # the guide's, step 2


def main() -> None:
    from earlybird.io.flightlogs import simulate_flight, write_tlog
    from earlybird.io.formats import plan_from_dict, read_plan_dict, read_scenario

    with tempfile.TemporaryDirectory() as tmp:
        scn, plan = Path(tmp) / "scenario.json", Path(tmp) / "plan.json"
        earlybird = [sys.executable, "-m", "earlybird.cli"]
        subprocess.run([*earlybird, "convert", "--from", "geojson",
                        str(HERE / "field-area.geojson"), "--settings",
                        str(HERE / "field-settings.toml"), "-o", str(scn)], check=True,
                       stdout=subprocess.DEVNULL)
        subprocess.run([*earlybird, "plan", str(scn), "-o", str(plan), *PLAN], check=True,
                       stdout=subprocess.DEVNULL)
        s = read_scenario(scn)
        flown = plan_from_dict(read_plan_dict(plan), s)
    folder = HERE / "field-logs"
    folder.mkdir(exist_ok=True)
    for u, drone in enumerate(s.drones):
        flight = list(flown.tours[u][0])
        log = simulate_flight(s, u, flight, hz=1.0, stop_after=2 if u == 1 else None,
                              wind=WIND)
        path = folder / f"{drone.id}.tlog"
        write_tlog(path, log["t"], log["xy"], log["velocity"], power_w=log["power_w"],
                   armed=log["armed"], system_id=u + 1, wind=log["wind"])
        print(f"wrote {path.relative_to(HERE.parent)}: {len(flight)} sites planned, "
              f"{len(log['t'])} s")


if __name__ == "__main__":
    main()
