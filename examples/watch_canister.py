#!/usr/bin/env python3
"""Watch the canister on its cable while the vehicle flies a leg, and plot it.

    slung-sitl run --speedup 10 &
    python examples/watch_canister.py --png canister.png

The canister is its own MAVLink system (the vehicle's sysid + 100, component MAV_COMP_ID_USER11): its
GLOBAL_POSITION_INT puts it on a map. The vehicle sends the cable's state as NAMED_VALUE_FLOATs:
``tension`` (N), ``swing`` (rad from the vertical; plotted in degrees), ``submerged`` (0..1), ``fill_ml`` and the canister's
offset from the quad ``load_dn``/``load_de``/``load_dd`` (m, NED). This script takes off in GUIDED,
flies ``--leg`` metres east and back, lands, and plots swing, tension and both altitudes against
simulated time.
"""
from __future__ import annotations

import argparse
import math
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed: the figure goes to a file
import matplotlib.pyplot as plt

from slung_sitl.testing import GroundClient, SitlError

ALT_M = 6.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="udpin:127.0.0.1:14550", help="pymavlink connection (default %(default)s)")
    ap.add_argument("--leg", type=float, default=20.0, help="metres east and back (default %(default)s)")
    ap.add_argument("--png", default="canister.png", help="where the plot goes (default %(default)s)")
    args = ap.parse_args(argv)

    gcs = GroundClient(args.url)
    named: dict[str, list[tuple[float, float]]] = {}   # name -> [(sim s, value)]
    load_alt: list[tuple[float, float]] = []            # canister altitude above home, m
    quad_alt: list[tuple[float, float]] = []

    def collect(m) -> None:   # every message the client receives, whichever wait is running
        if m.get_type() == "NAMED_VALUE_FLOAT" and m.get_srcSystem() == gcs.target_system:
            named.setdefault(m.name, []).append((m.time_boot_ms / 1000.0, m.value))
        elif m.get_type() == "GLOBAL_POSITION_INT":
            series = load_alt if m.get_srcSystem() == gcs.load_system else quad_alt
            series.append((m.time_boot_ms / 1000.0, m.relative_alt / 1000.0))

    try:
        gcs.wait_heartbeat(timeout=30)
        gcs.start_heartbeat()
        gcs.on_message = collect
        gcs.wait_armable()
        gcs.takeoff(ALT_M)
        home_n, home_e, _ = gcs.position()
        gcs.fly_to(home_n, home_e + args.leg, ALT_M, radius_m=1.0)
        gcs.sleep(5.0)                                   # let it swing out
        gcs.fly_to(home_n, home_e, ALT_M, radius_m=1.0)
        gcs.set_mode("LAND")
        gcs.wait_landed(timeout=60)
    except SitlError as e:
        print(f"watch_canister: {e}", file=sys.stderr)
        return 1
    finally:
        gcs.close()

    swing = [(t, math.degrees(v)) for t, v in named.get("swing", [])]     # the vehicle sends radians
    tension = named.get("tension", [])
    if not swing or not tension or not load_alt:
        print(f"watch_canister: no canister data (NAMED_VALUE_FLOATs: {sorted(named)}, "
              f"canister positions: {len(load_alt)})", file=sys.stderr)
        return 1
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    ax[0].plot(*zip(*swing))
    ax[0].set_ylabel("swing (deg)")
    ax[1].plot(*zip(*tension))
    ax[1].set_ylabel("cable tension (N)")
    ax[2].plot(*zip(*quad_alt), label="quad")
    ax[2].plot(*zip(*load_alt), label="canister")
    ax[2].set_ylabel("altitude above home (m)")
    ax[2].set_xlabel("simulated time (s)")
    ax[2].legend()
    fig.suptitle(f"canister on a {args.leg:g} m leg east and back")
    fig.tight_layout()
    fig.savefig(args.png, dpi=80)
    hanging = [v for _, v in tension if v > 0.5]      # the canister off the ground
    print(f"{len(swing)} swing, {len(tension)} tension, {len(load_alt)} canister positions")
    print(f"max swing {max(v for _, v in swing):.1f} deg, max tension {max(v for _, v in tension):.2f} N, "
          f"mean tension while hanging {sum(hanging) / max(1, len(hanging)):.2f} N")
    print(f"plot: {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
