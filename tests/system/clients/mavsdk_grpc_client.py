"""A MAVSDK-Python (mavsdk-grpc, its bundled mavsdk_server) script as a new user writes it, run in its
own process by tests/system/test_real_clients.py (a hang is bounded by the subprocess timeout).

    python mavsdk_grpc_client.py UDP_PORT GRPC_PORT PLAN_FILE

connect, health all ok, all parameters, take-off and land, ``mission_raw`` import of the ``.plan``,
upload, start, wait for the SAMPLE to be done and the vehicle to land. One line per step, "DONE" last.
"""
from __future__ import annotations

import asyncio
import json
import sys

import mavsdk_grpc as mavsdk


def say(*a):
    print(*a, flush=True)


async def first(agen, pred, timeout, what):
    async def run():
        async for x in agen:
            if pred(x):
                return x
    try:
        x = await asyncio.wait_for(run(), timeout)
    except asyncio.TimeoutError:
        say("TIMEOUT", what)
        raise SystemExit(1)
    say("OK", what)
    return x


async def main(udp_port: int, grpc_port: int, plan: str) -> int:
    drone = mavsdk.System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{udp_port}")
    await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connected")
    await first(drone.telemetry.health_all_ok(), lambda ok: ok, 30, "health_all_ok")
    params = await drone.param.get_all_params()
    say("PARAMS", len(params.int_params) + len(params.float_params))
    texts: list[str] = []

    async def collect():
        async for t in drone.telemetry.status_text():
            texts.append(t.text)
    collector = asyncio.ensure_future(collect())

    # take-off and land (MAVSDK for ArduPilot: GUIDED, then NAV_TAKEOFF with its take-off altitude)
    await drone.action.set_takeoff_altitude(3.0)
    await drone.action.arm()
    await drone.action.takeoff()
    await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.7, 60, "climbed")
    await drone.action.land()
    await first(drone.telemetry.armed(), lambda a: not a, 120, "landed_disarmed")

    # the project's .plan through MAVSDK's own QGC import, uploaded and flown
    data = await drone.mission_raw.import_qgroundcontrol_mission(plan)
    items = data.mission_items
    say("IMPORTED", json.dumps([[i.seq, i.frame, i.command, i.x, i.y, i.z] for i in items]))
    await drone.mission_raw.upload_mission(items)
    say("OK uploaded")
    await first(drone.telemetry.health_all_ok(), lambda ok: ok, 30, "armable_again")
    await drone.action.arm()
    await drone.mission_raw.start_mission()
    say("OK started")
    await first(drone.telemetry.in_air(), lambda a: a, 60, "in_air")
    await first(drone.telemetry.armed(), lambda a: not a, 600, "mission_landed_disarmed")
    await asyncio.sleep(0.5)
    collector.cancel()
    say("TEXTS", json.dumps([t for t in texts if t.startswith(("SAMPLE", "Mission", "Auto"))]))
    down = await drone.mission_raw.download_mission()
    say("DOWNLOADED", json.dumps([[i.seq, i.frame, i.command, i.x, i.y, i.z] for i in down]))
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3])))
