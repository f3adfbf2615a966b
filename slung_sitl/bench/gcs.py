"""A pymavlink ground station for the real-time benchmarks, run in its own process
(``python -m slung_sitl.bench.gcs --port P``): it listens on udp:127.0.0.1:P, waits for the vehicle's
heartbeat, beats at 1 Hz, reads (and parses) everything the vehicle streams at its default rates,
and obeys lines on its standard input:

* ``fly ALT``: GUIDED, arm, take off to ALT m (then it just keeps reading);
* ``mission``: upload a short mission (take off 5 m, a waypoint 10 m east, land), GUIDED, arm,
  MISSION_START; prints ``done`` once the vehicle has disarmed;
* ``quit`` (or end of input): exit.

It prints ``ready`` once it has the vehicle's heartbeat, ``ok`` after each command, ``error TEXT``
if a command failed. Every wait is bounded in wall time.
"""
from __future__ import annotations

import argparse
import math
import queue
import sys
import threading
import time

from mission.items import Cmd, Frame, MissionItem
from slung_sitl.testing import GroundClient, GroundClientError, mavlink


def short_mission(home_lat: float, home_lon: float, east_m: float = 10.0, alt_m: float = 5.0) -> list:
    """Home, take off to ``alt_m``, a waypoint ``east_m`` east of home, land there (a ~25 s flight)."""
    dlon = east_m / (111_320.0 * max(0.1, math.cos(math.radians(home_lat))))
    rel = int(Frame.GLOBAL_RELATIVE_ALT)
    return [
        MissionItem(0, int(Cmd.NAV_WAYPOINT), frame=int(Frame.GLOBAL), x=home_lat, y=home_lon, z=0.0),
        MissionItem(1, int(Cmd.NAV_TAKEOFF), frame=rel, x=home_lat, y=home_lon, z=alt_m),
        MissionItem(2, int(Cmd.NAV_WAYPOINT), frame=rel, x=home_lat, y=home_lon + dlon, z=alt_m),
        MissionItem(3, int(Cmd.NAV_LAND), frame=rel, x=home_lat, y=home_lon + dlon, z=0.0),
    ]


def _stdin_lines(q: queue.Queue) -> None:
    for line in sys.stdin:
        q.put(line.strip())
    q.put("quit")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=600.0, help="exit after this many wall seconds")
    a = ap.parse_args(argv)
    c = GroundClient(f"udpin:127.0.0.1:{a.port}")
    end = time.monotonic() + a.timeout
    cmds: queue.Queue = queue.Queue()
    threading.Thread(target=_stdin_lines, args=(cmds,), daemon=True).start()
    try:
        c.wait_heartbeat(timeout=60.0)
        c.start_heartbeat()
        print("ready", flush=True)
        flying_mission = False
        while time.monotonic() < end:
            try:
                line = cmds.get_nowait()
            except queue.Empty:
                line = None
            if line:
                word, *rest = line.split()
                try:
                    if word == "quit":
                        return 0
                    if word == "fly":
                        c.wait_armable(timeout=60.0)
                        c.set_mode("GUIDED")
                        c.arm()
                        if c.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0,
                                     float(rest[0]) if rest else 5.0) != mavlink.MAV_RESULT_ACCEPTED:
                            raise GroundClientError("take-off refused")
                    elif word == "mission":
                        gp = c.recv({"HOME_POSITION"}, 30.0)
                        if gp is None:
                            raise GroundClientError("no HOME_POSITION")
                        items = short_mission(gp.latitude / 1e7, gp.longitude / 1e7)
                        if c.upload_mission(items) != mavlink.MAV_MISSION_ACCEPTED:
                            raise GroundClientError("mission refused")
                        c.wait_armable(timeout=60.0)
                        c.set_mode("GUIDED")
                        c.arm()
                        if c.command(mavlink.MAV_CMD_MISSION_START, 0, 0) != mavlink.MAV_RESULT_ACCEPTED:
                            raise GroundClientError("MISSION_START refused")
                        flying_mission, seen_armed = True, False
                    print("ok", flush=True)
                except GroundClientError as e:
                    print(f"error {e}", flush=True)
                continue
            m = c.recv(None, 0.2)
            if flying_mission and m is not None and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                seen_armed = seen_armed or armed
                if seen_armed and not armed:      # (a heartbeat from before the arming may still come)
                    flying_mission = False
                    print("done", flush=True)
        return 1
    except GroundClientError as e:
        print(f"error {e}", flush=True)
        return 1
    finally:
        c.close()


if __name__ == "__main__":
    sys.exit(main())
