#!/usr/bin/env python3
"""Fly a mission with plain pymavlink (mavutil): the script you would write against ArduCopter SITL.

    slung-sitl run --speedup 10 &                          # sends to udp:127.0.0.1:14550
    python examples/mission_mavutil.py examples/square.waypoints

    # the same script, the same file, against ArduCopter's own SITL at the same spot:
    sim_vehicle.py -v ArduCopter -l 51.5055500,-0.1818817,25,0 --out udp:127.0.0.1:14550
    python examples/mission_mavutil.py examples/square.waypoints

Nothing here is slung-sitl's: ``pymavlink`` and the standard library only. The mission file is QGC WPL
110 (``.waypoints``: what MAVProxy's ``wp save`` and Mission Planner write; ``slung-sitl plan plan.yaml
-o plan.waypoints`` writes one from a sampling plan). The steps are MAVProxy's and QGC's with ArduCopter:

1. wait for the vehicle's HEARTBEAT, beat as a GCS at 1 Hz, ask for the telemetry (REQUEST_DATA_STREAM
   ALL at 4 Hz, MAVProxy's default: ArduCopter SITL streams nothing until asked);
2. upload with the mission protocol: MISSION_COUNT, answer each MISSION_REQUEST_INT (or MISSION_REQUEST)
   with its MISSION_ITEM_INT, until the MISSION_ACK;
3. wait until SYS_STATUS reports the pre-arm checks healthy (MAV_SYS_STATUS_PREARM_CHECK);
4. GUIDED, then arm and MAV_CMD_MISSION_START sent together (a vehicle at a high speed-up runs seconds
   of simulated time between two round trips, against DISARM_DELAY);
5. follow MISSION_CURRENT, MISSION_ITEM_REACHED and STATUSTEXT until the vehicle disarms after the
   mission (its last item, an RTL or a LAND, landed it).

Times printed are the vehicle's (``time_boot_ms``), so the output reads the same at any speed-up.
Exit status 0 when the vehicle flew to the last item and disarmed there. The kit's version of the same job,
with its waits and a sampling plan: ``examples/fly_plan.py``.
"""
from __future__ import annotations

import argparse
import sys
import time

from pymavlink import mavutil, mavwp

mavlink = mavutil.mavlink


class Vehicle:
    """One connection, its GCS heartbeat and the vehicle's clock, read in one place."""

    def __init__(self, url: str):
        self.conn = mavutil.mavlink_connection(url, source_system=255, source_component=190)
        self.t = 0.0           # vehicle time, s (time_boot_ms of the last message that had one)
        self.armed = False
        self.custom_mode = None
        self._beat = 0.0

    def recv(self, types, timeout: float = 5.0):
        """The next message of ``types`` from the vehicle within ``timeout`` wall seconds, else None;
        prints every STATUSTEXT and beats as a GCS meanwhile."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if time.monotonic() - self._beat >= 1.0:
                self._beat = time.monotonic()
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            m = self.conn.recv_match(blocking=True, timeout=0.1)
            if m is None or m.get_srcSystem() != self.conn.target_system:
                continue
            if getattr(m, "time_boot_ms", None):
                self.t = max(self.t, m.time_boot_ms / 1000.0)
            kind = m.get_type()
            if kind == "HEARTBEAT" and m.get_srcComponent() == 1:
                self.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                self.custom_mode = m.custom_mode
            elif kind == "STATUSTEXT":
                self.say(f"'{m.text}'")
            if kind in types:
                return m
        return None

    def say(self, text: str) -> None:
        print(f"[{self.t:7.1f} s] {text}", flush=True)

    def command(self, cmd: int, *params: float) -> None:
        self.conn.mav.command_long_send(self.conn.target_system, self.conn.target_component, cmd, 0,
                                        *(list(params) + [0.0] * 7)[:7])


def upload(v: Vehicle, path: str) -> int:
    """The mission protocol: MISSION_COUNT, each MISSION_ITEM_INT the vehicle asks for, its MISSION_ACK."""
    loader = mavwp.MAVWPLoader(v.conn.target_system, v.conn.target_component)
    n = loader.load(path)
    items = [loader.wp(i) for i in range(n)]
    for tries in range(3):
        v.conn.mav.mission_count_send(v.conn.target_system, v.conn.target_component, n,
                                      mavlink.MAV_MISSION_TYPE_MISSION)
        while True:
            m = v.recv({"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}, timeout=5.0)
            if m is None:
                break                                           # no answer: send the count again
            if m.get_type() == "MISSION_ACK":
                if m.type != mavlink.MAV_MISSION_ACCEPTED:
                    raise SystemExit(f"mission refused: {mavlink.enums['MAV_MISSION_RESULT'][m.type].name}")
                return n
            w = items[m.seq]
            v.conn.mav.mission_item_int_send(
                v.conn.target_system, v.conn.target_component, m.seq, w.frame, w.command, w.current,
                w.autocontinue, w.param1, w.param2, w.param3, w.param4,
                int(round(w.x * 1e7)), int(round(w.y * 1e7)), w.z, mavlink.MAV_MISSION_TYPE_MISSION)
    raise SystemExit("mission upload: no answer from the vehicle")


def acks(v: Vehicle, wanted: dict[int, str]) -> None:
    """Every command of ``wanted`` (command -> what, for the message) ACCEPTED, in whatever order."""
    results: dict[int, int] = {}
    while len(results) < len(wanted):
        m = v.recv({"COMMAND_ACK"}, timeout=5.0)
        if m is None:
            break
        if m.command in wanted:
            results[m.command] = m.result
    for cmd, what in wanted.items():
        if results.get(cmd) != mavlink.MAV_RESULT_ACCEPTED:
            why = "no answer" if cmd not in results else mavlink.enums["MAV_RESULT"][results[cmd]].name
            raise SystemExit(f"{what} refused: {why}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission", help="QGC WPL 110 .waypoints file (item 0 = home)")
    ap.add_argument("--url", default="udpin:127.0.0.1:14550", help="pymavlink connection (default %(default)s)")
    ap.add_argument("--limit", type=float, default=900.0, help="simulated seconds the flight may take")
    args = ap.parse_args(argv)

    v = Vehicle(args.url)
    if v.conn.wait_heartbeat(timeout=30) is None:
        print(f"mission_mavutil: no HEARTBEAT on {args.url}", file=sys.stderr)
        return 1
    v.conn.mav.request_data_stream_send(v.conn.target_system, v.conn.target_component,
                                        mavlink.MAV_DATA_STREAM_ALL, 4, 1)
    n = upload(v, args.mission)
    v.say(f"uploaded {n - 1} items from {args.mission}")

    bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
    while not ((s := v.recv({"SYS_STATUS"}, timeout=60.0)) and s.onboard_control_sensors_health & bit):
        if s is None:
            raise SystemExit("no SYS_STATUS: is the vehicle streaming?")
    v.say("pre-arm checks passed")

    v.conn.set_mode("GUIDED")                                   # SET_MODE with ArduCopter's number
    while v.custom_mode != v.conn.mode_mapping()["GUIDED"]:
        if v.recv({"HEARTBEAT"}, timeout=5.0) is None:
            raise SystemExit("GUIDED refused")
    v.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    v.command(mavlink.MAV_CMD_MISSION_START, 0, 0)
    acks(v, {mavlink.MAV_CMD_COMPONENT_ARM_DISARM: "arming", mavlink.MAV_CMD_MISSION_START: "mission start"})
    v.say("armed, mission started")

    current, reached, start, was_armed = None, set(), v.t, False
    while not (was_armed and not v.armed):    # (the HEARTBEAT after the ACK says armed, then disarmed)
        m = v.recv({"MISSION_CURRENT", "MISSION_ITEM_REACHED", "HEARTBEAT"}, timeout=30.0)
        if m is None or v.t - start > args.limit:
            print(f"mission_mavutil: mission not over after {v.t - start:.0f} s", file=sys.stderr)
            return 1
        if m.get_type() == "MISSION_CURRENT" and m.seq != current:
            current = m.seq
            v.say(f"current item {m.seq} of {n - 1}")
        elif m.get_type() == "MISSION_ITEM_REACHED" and m.seq not in reached:
            reached.add(m.seq)
            v.say(f"reached item {m.seq}")
        was_armed = was_armed or v.armed
    v.say(f"disarmed after {v.t - start:.1f} s; reached items {sorted(reached)}")
    return 0 if current == n - 1 else 1


if __name__ == "__main__":
    sys.exit(main())
