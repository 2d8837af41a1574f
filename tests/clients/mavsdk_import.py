"""Import QGroundControl .plan files with MAVSDK, as a ground station would.

MAVSDK's plugins need a vehicle: pymavlink plays one, sending heartbeats to
MAVSDK over loopback UDP. Prints one JSON line per file: its name, the
imported items' commands, their param 4 (yaw), frames and x, y, z. Run as a child process,
so that a crash in the C library fails the calling test instead of pytest.
"""

import json
import os
import socket
import sys
import threading
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.mission_raw import MissionRaw
from pymavlink import mavutil


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(folder: str) -> None:
    port = _free_port()
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    done = threading.Event()

    def heartbeats() -> None:
        link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                          source_component=1)
        deadline = time.monotonic() + 30  # bounded, whatever happens
        while not done.is_set() and time.monotonic() < deadline:
            link.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                                    mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
            time.sleep(0.2)

    threading.Thread(target=heartbeats, daemon=True).start()
    system = sdk.first_autopilot(10.0)
    if system is None:
        raise SystemExit("no vehicle discovered")
    raw = MissionRaw(system)
    for name in sorted(os.listdir(folder)):
        items = raw.import_qgroundcontrol_mission(os.path.join(folder, name)).mission_items
        print(json.dumps({"file": name, "commands": [i.command for i in items],
                          "param4": [None if i.param4 != i.param4 else i.param4
                                     for i in items],
                          "frames": [i.frame for i in items],
                          "xyz": [[i.x, i.y, i.z] for i in items]}), flush=True)
    done.set()


if __name__ == "__main__":
    main(sys.argv[1])
