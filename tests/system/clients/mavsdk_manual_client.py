"""A MAVSDK-Python (mavsdk-grpc) script flying by its ``manual_control`` plugin, run in its own process by
tests/system/test_rc_clients.py (the protocol path of MAVSDK-Python's ``manual_control`` example, kept
here so that CI without the example's checkout tests it; SYSID_MYGCS must be MAVSDK's 245, as with
ArduPilot).

    python mavsdk_manual_client.py UDP_PORT GRPC_PORT

Sticks centred, arm, take off, ``start_position_control`` (POSHOLD), then 10 Hz of inputs: roll right
for 3 s, centred for 4 s. One line per step, "DONE" last.
"""
from __future__ import annotations

import asyncio
import sys

import mavsdk_grpc as mavsdk
from mavsdk_grpc_client import first, say


async def hold(drone, roll, seconds):
    for _ in range(int(seconds * 10)):
        await drone.manual_control.set_manual_control_input(0.0, roll, 0.5, 0.0)
        await asyncio.sleep(0.1)


async def main(udp_port: int, grpc_port: int) -> int:
    drone = mavsdk.System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{udp_port}")
    await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connected")
    await first(drone.telemetry.health(), lambda h: h.is_global_position_ok and h.is_home_position_ok, 30, "health")
    await drone.manual_control.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    await drone.action.arm()
    say("OK armed")
    await drone.action.set_takeoff_altitude(4.0)
    await drone.action.takeoff()
    await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 3.5, 30, "takeoff")
    await drone.manual_control.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    await drone.manual_control.start_position_control()
    say("OK position control")
    await hold(drone, 0.6, 3.0)
    say("OK rolled")
    await hold(drone, 0.0, 4.0)
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main(int(sys.argv[1]), int(sys.argv[2]))))
