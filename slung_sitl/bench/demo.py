"""Speed of the whole demo (``slung-sitl bench --only demo``; docs/performance.md): ``slung-sitl demo``
as a user runs it, the vehicle as ``slung-sitl run`` in its own process and the pymavlink ground
client over UDP, built-in mission, ``--speedup max``.

``demo_wall_s``: the whole demo (process start-up, upload, flight); ``demo_rtf``: simulated seconds per
wall second of the mission (MISSION_START accepted to the disarmed heartbeat);
``demo_flight_sim_s`` / ``demo_flight_wall_s``: its two parts; ``demo_ok``: the demo's verdict.
"""
from __future__ import annotations

import tempfile

from slung_sitl.demo import fly_mission


def bench_demo(quick: bool = False) -> dict:
    with tempfile.TemporaryDirectory() as d:
        res = fly_mission(out_dir=d, quiet=True)
    fw, fs = res["flight_wall_s"], res["flight_sim_s"]
    return {"demo_wall_s": round(res["wall_s"], 2),
            "demo_rtf": round(fs / fw, 1) if fw and fs else None,
            "demo_flight_sim_s": round(fs, 1) if fs else None, "demo_flight_wall_s": round(fw, 2) if fw else None,
            "demo_ok": res["ok"]}
