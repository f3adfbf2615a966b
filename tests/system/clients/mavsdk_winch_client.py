"""MAVSDK-Python's winch plugin (mavsdk-grpc, its bundled mavsdk_server) as a user drives it, run in its
own process by tests/system/test_winch_clients.py (a hang is bounded by the subprocess timeout). The
plugin addresses every DO_WINCH to MAV_COMP_ID_WINCH and waits for that component's COMMAND_ACK: the
protocol path of MAVSDK-Python's examples/winch.py, so that CI (no checkout of it) tests it too.

    python mavsdk_winch_client.py UDP_PORT GRPC_PORT

connect, take off to 8 m, then: relative_length_control +2 m at 0.5 m/s, watch WINCH_STATUS reach
2.25 m; rate_control -0.4 m/s; hold; a length beyond the drum (refused), deliver (refused); retract,
watch FULLY_RETRACTED; load_payload; relax. One line per step, "DONE" last.
"""
from __future__ import annotations

import asyncio
import sys

import mavsdk_grpc as mavsdk
from mavsdk_grpc.winch import WinchError
from mavsdk_grpc_client import first, say      # (this folder: the script's own)


async def refused(coro, what):
    try:
        await coro
    except WinchError as e:
        say("REFUSED", what, e._result.result)
        return
    say("ACCEPTED", what)


async def main(udp_port: int, grpc_port: int) -> int:
    drone = mavsdk.System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{udp_port}")
    await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connected")
    await first(drone.telemetry.health_all_ok(), lambda ok: ok, 30, "health_all_ok")
    s = await first(drone.winch.status(), lambda s: True, 20, "status")
    say("STATUS", round(s.line_length_m, 3), s.status_flags.healthy, s.status_flags.fully_retracted)
    await drone.action.set_takeoff_altitude(8.0)
    await drone.action.arm()
    await drone.action.takeoff()
    await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 7.5, 60, "climbed")

    await drone.winch.relative_length_control(1, 2.0, 0.5)
    say("OK relative_length_control")
    s = await first(drone.winch.status(), lambda s: s.speed_m_s > 0.45, 20, "paying_out")
    say("SPEED", round(s.speed_m_s, 3), s.status_flags.moving)
    s = await first(drone.winch.status(), lambda s: abs(s.line_length_m - 2.25) < 0.02 and not s.status_flags.moving,
                    30, "length_reached")
    say("LENGTH", round(s.line_length_m, 3), round(s.tension_kg, 3))
    await drone.winch.rate_control(1, -0.4)
    s = await first(drone.winch.status(), lambda s: s.speed_m_s < -0.35, 20, "reeling_in")
    await drone.winch.hold(1)
    s = await first(drone.winch.status(), lambda s: not s.status_flags.moving, 20, "held")
    say("HELD", round(s.line_length_m, 3))
    await refused(drone.winch.relative_length_control(1, 50.0, 0.5), "beyond_drum")
    await refused(drone.winch.deliver(1), "deliver")
    await drone.winch.retract(1)
    s = await first(drone.winch.status(), lambda s: s.status_flags.fully_retracted, 30, "retracted")
    say("RETRACTED", round(s.line_length_m, 3))
    await drone.winch.load_payload(1)
    say("OK load_payload")
    await drone.winch.relax(1)
    s = await first(drone.winch.status(), lambda s: not s.status_flags.clutch_engaged, 20, "relaxed")
    await drone.action.land()
    await first(drone.telemetry.armed(), lambda a: not a, 120, "landed_disarmed")
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main(int(sys.argv[1]), int(sys.argv[2]))))
