"""A dronekit (dronekit2) script as its documentation writes it, run in its own process by
tests/system/test_real_clients.py.

    python dronekit_client.py UDP_PORT

``connect(wait_ready=True)``, ``is_armable`` (EKF_STATUS_REPORT), ``version``, ``rangefinder``, then
GUIDED, arm, ``simple_takeoff(3)``, ``simple_goto`` 10 m north, LAND. One line per step, "DONE" last.
"""
from __future__ import annotations

import math
import sys
import time

from dronekit import LocationGlobalRelative, VehicleMode, connect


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


def main(port: int) -> int:
    vehicle = connect(f"udpin:127.0.0.1:{port}", wait_ready=True, timeout=60, heartbeat_timeout=30)
    say("OK connected")
    wait(lambda: vehicle.is_armable, 2.0, "is_armable")          # the "wait for vehicle to initialise" loop
    wait(lambda: vehicle.ekf_ok, 2.0, "ekf_ok")
    wait(lambda: vehicle.version.major is not None, 5.0, "version")
    v = vehicle.version
    say("VERSION", v.major, v.minor, v.patch, v.release_type(), v.is_stable())
    wait(lambda: vehicle.rangefinder.distance is not None, 5.0, "rangefinder")
    say("RANGE", vehicle.rangefinder.distance)
    vehicle.mode = VehicleMode("GUIDED")
    wait(lambda: vehicle.mode.name == "GUIDED", 10, "guided")
    vehicle.armed = True
    wait(lambda: vehicle.armed, 10, "armed")
    vehicle.simple_takeoff(3.0)
    wait(lambda: vehicle.location.global_relative_frame.alt >= 3.0 * 0.95, 60, "takeoff")
    here = vehicle.location.global_relative_frame
    goal = LocationGlobalRelative(here.lat + 10.0 / 111_195.0, here.lon, 3.0)
    vehicle.simple_goto(goal)

    def dist():
        p = vehicle.location.global_relative_frame
        return math.hypot((p.lat - goal.lat) * 111_195.0, (p.lon - goal.lon) * 111_195.0 * math.cos(math.radians(p.lat)))
    wait(lambda: dist() < 1.0, 60, "goto")
    say("AT", vehicle.location.global_relative_frame.lat, vehicle.location.global_relative_frame.lon)
    vehicle.mode = VehicleMode("LAND")
    wait(lambda: not vehicle.armed, 120, "landed_disarmed")
    vehicle.close()
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
