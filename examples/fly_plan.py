#!/usr/bin/env python3
"""Fly a sampling mission from a YAML plan over MAVLink and print its progress.

    slung-sitl plan --example > plan.yaml          # the built-in mission as a plan to edit
    slung-sitl run --speedup 10 &                  # the vehicle; it sends to udp:127.0.0.1:14550
    python examples/fly_plan.py plan.yaml          # this script listens there

The plan is checked and turned into mission items (the same code as ``slung-sitl plan``), uploaded
with MISSION_COUNT / MISSION_ITEM_INT, and started as QGC does with ArduCopter (GUIDED, arm,
MAV_CMD_MISSION_START). Progress: MISSION_CURRENT, MISSION_ITEM_REACHED, the sample phases
(STATUSTEXT "SAMPLE <seq>: <phase>: ..."), altitude. Exit status 0 when every sample came home filled
and the vehicle landed and disarmed. The same job in plain pymavlink, without the kit:
``examples/mission_mavutil.py``.
"""
from __future__ import annotations

import argparse
import re
import sys

from mission.items import Cmd
from slung_sitl.testing import GroundClient, SitlError, mavlink, read_mission


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan", help="sampling plan YAML (or .waypoints / .plan)")
    ap.add_argument("--url", default="udpin:127.0.0.1:14550", help="pymavlink connection (default %(default)s)")
    ap.add_argument("--limit", type=float, default=1800.0, help="simulated seconds the flight may take")
    args = ap.parse_args(argv)

    try:
        items = read_mission(args.plan)
    except ValueError as e:                    # physics.schema.ConfigError: names each bad field
        print(f"fly_plan: {e}", file=sys.stderr)
        return 2
    gcs = GroundClient(args.url)
    try:
        gcs.wait_heartbeat(timeout=30)
        gcs.start_heartbeat()
        gcs.on_text = lambda severity, text: print(f"[{gcs.sim_time:7.1f} s] {text}", flush=True)
        gcs.upload_mission(items)
        print(f"uploaded {len(items) - 1} items from {args.plan}")
        gcs.wait_armable()
        gcs.start_mission()
        seen = {"seq": None}

        def progress(m) -> bool:
            t = m.get_type()
            if t == "MISSION_CURRENT" and m.seq != seen["seq"]:
                seen["seq"] = m.seq
                print(f"[{gcs.sim_time:7.1f} s] current item {m.seq} of {len(items) - 1}, "
                      f"alt {gcs.relative_alt or 0.0:.1f} m, mode {gcs.mode}", flush=True)
            elif t == "MISSION_ITEM_REACHED":
                print(f"[{gcs.sim_time:7.1f} s] reached item {m.seq}", flush=True)
            return gcs.armed is False and gcs.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
        gcs.wait_for("the end of the mission (landed and disarmed)",
                     {"MISSION_CURRENT", "MISSION_ITEM_REACHED", "HEARTBEAT", "EXTENDED_SYS_STATE"},
                     progress, timeout=args.limit)
        done = [t for _, _, t in gcs.texts if re.match(r"SAMPLE \d+: done", t)]
        samples = sum(1 for it in items if it.command == Cmd.SAMPLE)
        filled = sum("(filled)" in t for t in done)
        print(f"landed and disarmed at t={gcs.sim_time:.1f} s: {filled} of {samples} samples filled")
        for t in done:
            print("  " + t)
        return 0 if filled == samples else 1
    except SitlError as e:
        print(f"fly_plan: {e}", file=sys.stderr)
        return 1
    finally:
        gcs.close()


if __name__ == "__main__":
    sys.exit(main())
