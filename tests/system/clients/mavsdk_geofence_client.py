"""MAVSDK-Python's geofence plugin (mavsdk-grpc, its bundled mavsdk_server) as a user drives it, run in its
own process by tests/system/test_fence_clients.py (a hang is bounded by the subprocess timeout).

    python mavsdk_geofence_client.py UDP_PORT GRPC_PORT

connect, home, upload an inclusion polygon around home and an exclusion circle, download it back, try
a circle of radius 0 (as MAVSDK's examples/geofence.py sends for "no circle": mavsdk_server refuses it
itself, nothing is sent), clear; then
``mission_raw``'s rally points: upload two, download them, try one 1 km out (beyond RALLY_LIMIT_KM:
refused, the stored ones kept). One line per step, "DONE" last.
"""
from __future__ import annotations

import asyncio
import json
import sys

import mavsdk_grpc as mavsdk
from mavsdk_grpc.geofence import Circle, FenceType, GeofenceData, GeofenceError, Point, Polygon
from mavsdk_grpc.mission_raw import MissionItem, MissionRawError

RALLY_POINT, RELATIVE_INT, RALLY = 5100, 6, 2     # MAV_CMD_NAV_RALLY_POINT, GLOBAL_RELATIVE_ALT_INT, RALLY


def say(*a):
    print(*a, flush=True)


async def main(udp_port: int, grpc_port: int) -> int:
    drone = mavsdk.System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{udp_port}")
    async for s in drone.core.connection_state():
        if s.is_connected:
            break
    async for home in drone.telemetry.home():
        lat, lon = home.latitude_deg, home.longitude_deg
        break
    say("HOME", lat, lon)
    d = 0.0004      # ~45 m in latitude, ~28 m in longitude at 51.5 deg
    polygon = Polygon([Point(lat - d, lon - d), Point(lat + d, lon - d), Point(lat + d, lon + d),
                       Point(lat - d, lon + d)], FenceType.INCLUSION)
    circle = Circle(Point(lat + 0.0002, lon), 10.0, FenceType.EXCLUSION)
    await drone.geofence.upload_geofence(GeofenceData([polygon], [circle]))
    say("OK uploaded")
    items = await drone.mission_raw.download_geofence()
    say("UPLOADED", json.dumps([[i.command, i.param1] for i in items]))
    try:
        await drone.geofence.upload_geofence(GeofenceData([polygon], [Circle(Point(0, 0), 0, FenceType.INCLUSION)]))
        say("ACCEPTED radius 0")
    except GeofenceError as e:
        say("REFUSED radius 0", str(e).replace("\n", " "))
    items = await drone.mission_raw.download_geofence()
    say("KEPT", len(items))
    await drone.geofence.clear_geofence()
    say("OK cleared")

    def rally(seq, la, lo, alt):
        return MissionItem(seq, RELATIVE_INT, RALLY_POINT, 0, 1, 0, 0, 0, 0, round(la * 1e7), round(lo * 1e7),
                           alt, RALLY)
    await drone.mission_raw.upload_rally_points([rally(0, lat + 0.0002, lon, 12.0), rally(1, lat, lon - 0.0003, 9.0)])
    say("OK rally uploaded")
    items = await drone.mission_raw.download_rallypoints()
    say("RALLY", json.dumps([[i.command, i.frame, i.x, i.y, i.z] for i in items]))
    try:
        await drone.mission_raw.upload_rally_points([rally(0, lat + 0.009, lon, 12.0)])
        say("ACCEPTED far rally")
    except MissionRawError as e:
        say("REFUSED far rally", str(e).replace("\n", " "))
    items = await drone.mission_raw.download_rallypoints()
    say("RALLY KEPT", len(items))
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main(int(sys.argv[1]), int(sys.argv[2]))))
