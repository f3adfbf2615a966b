"""``slung-sitl bench --only kit``: the test kit's start-to-armable time (the ``sitl`` fixture's set-up).

Wall seconds from :meth:`SitlVehicle.start` to a vehicle reporting its pre-arm checks healthy (child
process start, imports, ``build_vehicle``, first HEARTBEAT, the 0.5 s simulated boot), at speed-up 1
(the slowest case: the boot runs in real time) and at max; median, min and max of several starts.
"""
from __future__ import annotations

import statistics
import tempfile

from slung_sitl.testing.vehicle import SitlVehicle


def start_to_armable(speedup, runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory(prefix="slung-sitl-bench-") as d:
            v = SitlVehicle(d, speedup=speedup)
            try:
                v.start()
                out.append(v.start_wall_s)
            finally:
                v.stop()
    return out


def bench_kit(quick: bool = False) -> dict:
    runs = 3 if quick else 5
    res: dict = {}
    for name, speedup in (("1", 1), ("max", "max")):
        t = start_to_armable(speedup, runs)
        res[f"kit_armable_wall_s_{name}"] = round(statistics.median(t), 2)
        res[f"kit_armable_wall_s_{name}_range"] = [round(min(t), 2), round(max(t), 2)]
    return res
