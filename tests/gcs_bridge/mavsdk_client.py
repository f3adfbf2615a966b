"""MAVSDK (pip mavsdk 4.x, ctypes over libcmavsdk) client used by test_bridge_mavsdk.py, run in its
own process so that a hang in the C library can be bounded by a subprocess timeout.

Usage: python mavsdk_client.py PORT  -> prints one line per step, "DONE" at the end.
"""
from __future__ import annotations

import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.telemetry import Telemetry


def wait(pred, timeout, what):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            if pred():
                print("OK", what, flush=True)
                return
        except Exception:  # not available yet
            pass
        time.sleep(0.1)
    print("TIMEOUT", what, flush=True)
    sys.exit(1)


def main(port: int) -> int:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = sdk.first_autopilot(15.0)
    if system is None:
        print("TIMEOUT autopilot", flush=True)
        return 1
    print("OK autopilot", flush=True)
    tel = Telemetry(system)
    act = Action(system)
    wait(lambda: tel.health().is_gyrometer_calibration_ok and tel.health().is_accelerometer_calibration_ok
         and tel.health().is_magnetometer_calibration_ok, 15, "sensors")
    wait(lambda: tel.health().is_global_position_ok and tel.health().is_local_position_ok, 15, "position")
    wait(lambda: tel.health().is_home_position_ok, 15, "home")
    wait(lambda: tel.health().is_armable, 15, "armable")
    h = tel.home()
    print("HOME", h.latitude_deg, h.longitude_deg, flush=True)
    act.set_takeoff_altitude(3.0)
    act.arm()
    wait(lambda: tel.armed(), 10, "armed")
    act.takeoff()
    wait(lambda: tel.position().relative_altitude_m > 2.5, 20, "climbed")
    wait(lambda: tel.in_air(), 10, "in_air")
    print("MODE", tel.flight_mode(), flush=True)
    act.land()
    wait(lambda: not tel.armed(), 30, "landed_disarmed")
    print("DONE", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
