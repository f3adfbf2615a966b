#!/usr/bin/env python3
"""A GCS-loss drill: the ground station goes silent while the vehicle is away from home.

    slung-sitl run --speedup 10 &
    python examples/gcs_loss_drill.py --action rtl

The script sets the GCS failsafe (FS_GCS_ENABLE: 1 = RTL, 5 = LAND; FS_GCS_TIMEOUT seconds of *wall*
time, as the vehicle measures a GCS with the GCS's clock), takes off, flies ``--away`` metres north in
GUIDED, then stops sending its heartbeat. It waits for the failsafe's STATUSTEXT and the mode change,
resumes the heartbeat (the vehicle says "GCS link regained" and carries on: as ArduCopter, it does
not go back to GUIDED), and waits until the vehicle has landed and disarmed. Because the timeout is
wall-clock time, a vehicle at ``--speedup max`` would hover for minutes of simulated time (and drain
its battery) before it noticed; the script therefore slows the simulation to ``--drill-speedup`` for
the silence with the SIM_SPEEDUP parameter, and puts the speed back afterwards. It prints the timeline
and where it landed; exit status 0 when the expected action happened and it landed (within 1.5 m of
home for RTL).
"""
from __future__ import annotations

import argparse
import math
import sys
import time

from slung_sitl.testing import GroundClient, SitlError

ACTIONS = {"rtl": (1, "RTL"), "land": (5, "LAND")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="udpin:127.0.0.1:14550", help="pymavlink connection (default %(default)s)")
    ap.add_argument("--action", choices=sorted(ACTIONS), default="rtl", help="failsafe action (default %(default)s)")
    ap.add_argument("--away", type=float, default=15.0, help="metres north of home when the link drops")
    ap.add_argument("--timeout", type=float, default=2.0, help="FS_GCS_TIMEOUT, wall s (default %(default)s)")
    ap.add_argument("--drill-speedup", type=float, default=10.0,
                    help="simulation speed during the silence, at most (default %(default)s)")
    args = ap.parse_args(argv)
    enable, mode = ACTIONS[args.action]

    gcs = GroundClient(args.url)

    def say(text: str) -> None:
        print(f"[{gcs.sim_time or 0.0:7.1f} s] {text}", flush=True)
    try:
        gcs.wait_heartbeat(timeout=30)
        gcs.start_heartbeat()
        gcs.set_param("FS_GCS_ENABLE", enable)
        gcs.set_param("FS_GCS_TIMEOUT", args.timeout)
        gcs.wait_armable()
        alt = gcs.takeoff(5.0)
        home = gcs.position()
        say(f"took off to {alt:.1f} m")
        gcs.fly_to(home[0] + args.away, home[1], 5.0, radius_m=1.0)
        say(f"{args.away:g} m north of home: the GCS goes silent")
        speedup = gcs.get_param("SIM_SPEEDUP")          # 0 = as fast as it can
        if speedup == 0 or speedup > args.drill_speedup:
            gcs.set_param("SIM_SPEEDUP", args.drill_speedup)
        gcs.pause_heartbeat(True)
        silent_from = time.monotonic()
        text = gcs.wait_statustext(r"Failsafe: GCS link lost", timeout=10 * args.timeout * args.drill_speedup + 30)
        say(f"vehicle: {text!r} after {time.monotonic() - silent_from:.1f} s of wall-clock silence")
        gcs.wait_mode(mode, timeout=10)
        say(f"mode {mode}")
        gcs.pause_heartbeat(False)
        gcs.heartbeat()
        say(f"vehicle: {gcs.wait_statustext(r'GCS link regained', timeout=30)!r}")
        gcs.set_param("SIM_SPEEDUP", speedup)
        gcs.wait_landed(timeout=180)
        n, e, _ = gcs.position()
        dist = math.hypot(n - home[0], e - home[1])
        say(f"landed and disarmed {dist:.2f} m from home, mode {gcs.mode}")
    except SitlError as e:
        print(f"gcs_loss_drill: {e}", file=sys.stderr)
        return 1
    finally:
        gcs.close()
    ok = dist <= 1.5 if args.action == "rtl" else abs(dist - args.away) <= 2.0
    print("drill " + ("passed" if ok else "FAILED: landed in the wrong place"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
