"""dronekit's mission API as its documentation uses it (``vehicle.commands``), run in its own process by
tests/system/test_real_clients.py; the protocol paths of dronekit's ``mission_basic`` and
``mission_import_export`` examples.

    python dronekit_mission_client.py UDP_PORT

``commands.download()`` of the empty mission (dronekit asks for item 0 whatever the count: home),
``clear()`` / ``add(Command(...))`` / ``upload()`` (MISSION_CLEAR_ALL, MISSION_COUNT, then MISSION_ITEM
in reply to each MISSION_REQUEST), the download again, ``commands.next = 0`` (MISSION_SET_CURRENT 0:
item 1, as ArduPilot). One line per step, "DONE" last.
"""
from __future__ import annotations

import json
import sys
import time

from dronekit import Command, connect
from pymavlink import mavutil

L = mavutil.mavlink


def say(*a):
    print(*a, flush=True)


def wait(pred, timeout, what):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            say("OK", what, f"{time.monotonic() - t0:.2f}")
            return
        time.sleep(0.05)
    say("TIMEOUT", what)
    raise SystemExit(1)


def download(vehicle):
    cmds = vehicle.commands
    cmds.download()
    cmds.wait_ready(timeout=30)
    return [[c.command, c.frame, round(c.x, 6), round(c.y, 6), round(c.z, 2)] for c in cmds]


def main(port: int) -> int:
    vehicle = connect(f"udpin:127.0.0.1:{port}", wait_ready=True, timeout=60, heartbeat_timeout=30)
    say("OK connected")
    say("EMPTY", json.dumps(download(vehicle)))
    home = vehicle.home_location
    say("HOME", home.lat, home.lon, home.alt)
    cmds = vehicle.commands
    cmds.clear()
    cmds.add(Command(0, 0, 0, L.MAV_FRAME_GLOBAL_RELATIVE_ALT, L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 10))
    for k in range(1, 3):
        cmds.add(Command(0, 0, 0, L.MAV_FRAME_GLOBAL_RELATIVE_ALT, L.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0,
                         home.lat + k * 1e-4, home.lon, 10 + k))
    cmds.upload(timeout=30)
    say("OK uploaded")
    say("DOWNLOADED", json.dumps(download(vehicle)))
    vehicle.commands.next = 2
    wait(lambda: vehicle.commands.next == 2, 10, "next=2")
    vehicle.commands.next = 0
    wait(lambda: vehicle.commands.next == 1, 10, "next=0 is item 1")
    vehicle.close()
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
