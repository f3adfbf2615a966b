#!/usr/bin/env python3
"""A parameter sweep over PARAM_SET: fly the same GUIDED leg once per value and tabulate the swing.

    slung-sitl run --speedup 20 &
    python examples/param_sweep.py --param WPNAV_ACCEL --values 50,150,500

(At ``--speedup max`` the vehicle polls its streams every 20 ms of wall time, a few simulated seconds
apart: too seldom for the 2 Hz ``swing`` value to catch a leg's peak.)

For each value the script sets the parameter (PARAM_SET, checked against the PARAM_VALUE echo: a value
out of range is refused by the vehicle and reported), flies ``--leg`` metres east from a hover and back
at ``--alt``, and records from the NAMED_VALUE_FLOAT ``swing`` (rad, printed in degrees) the largest
swing of the canister and the time the legs took (simulated seconds). Before the first value it hovers
until the lift-off's swing has died down, so that the first leg's figure is the leg's own. The vehicle stays in the air between values.
Default: WPNAV_ACCEL (cm/s/s, the navigator's horizontal acceleration limit): a harder start and stop
swings the canister more and makes the legs shorter. Any parameter works (``slung-sitl params``).
"""
from __future__ import annotations

import argparse
import math
import sys

from slung_sitl.testing import GroundClient, SitlError

SETTLE_S = 8.0      # simulated s of hover after the take-off


def fly_leg(gcs: GroundClient, north: float, east: float, alt: float, leg: float) -> tuple[float, float]:
    """(max swing deg, simulated s) of a leg ``leg`` m east of (north, east) and back, with a hold at each end."""
    swing = [0.0]

    def watch(m):
        if m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "swing":
            swing[0] = max(swing[0], math.degrees(m.value))
    gcs.on_message = watch
    t0 = gcs.sim_time
    try:
        gcs.fly_to(north, east + leg, alt, radius_m=0.5)
        gcs.sleep(3.0)
        gcs.fly_to(north, east, alt, radius_m=0.5)
        took = gcs.sim_time - t0
        gcs.sleep(3.0)
    finally:
        gcs.on_message = None
    return swing[0], took


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="udpin:127.0.0.1:14550", help="pymavlink connection (default %(default)s)")
    ap.add_argument("--param", default="WPNAV_ACCEL", help="parameter to sweep (default %(default)s)")
    ap.add_argument("--values", default="50,150,500", help="comma-separated values (default %(default)s)")
    ap.add_argument("--leg", type=float, default=15.0, help="leg length east, m (default %(default)s)")
    ap.add_argument("--alt", type=float, default=6.0, help="altitude above home, m (default %(default)s)")
    args = ap.parse_args(argv)
    values = [float(v) for v in args.values.split(",")]

    gcs = GroundClient(args.url)
    rows = []
    try:
        gcs.wait_heartbeat(timeout=30)
        gcs.start_heartbeat()
        before = gcs.get_param(args.param)
        gcs.wait_armable()
        gcs.takeoff(args.alt)
        gcs.sleep(SETTLE_S)                      # the lift-off's swing dies down before the first leg
        north, east, _ = gcs.position()
        for v in values:
            in_force = gcs.set_param(args.param, v)
            swing, took = fly_leg(gcs, north, east, args.alt, args.leg)
            rows.append((in_force, swing, took))
            print(f"{args.param} = {in_force:g}: max swing {swing:5.1f} deg, legs {took:5.1f} s", flush=True)
        gcs.set_param(args.param, before)
        gcs.set_mode("LAND")
        gcs.wait_landed(timeout=60)
    except SitlError as e:
        print(f"param_sweep: {e}", file=sys.stderr)
        return 1
    finally:
        gcs.close()
    print()
    print(f"| {args.param} | max swing (deg) | {args.leg:g} m east and back (s) |")
    print("|---|---|---|")
    for v, swing, took in rows:
        print(f"| {v:g} | {swing:.1f} | {took:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
