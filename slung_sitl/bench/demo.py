"""Speed of the whole demo (``slung-sitl bench --only demo``; docs/performance.md): ``slung-sitl demo``
as a user runs it, the vehicle as ``slung-sitl run`` in its own process and the pymavlink ground
client over UDP, built-in mission, ``--speedup max``.

A run is as many demos in a row (seeds 0, 1, ...) as take >= 10 s of mission wall time together;
``demo_rtf``: simulated seconds per wall second of their missions (MISSION_START accepted to the
disarmed heartbeat), the median of 3 runs with ``_min`` / ``_max``; ``demo_wall_s``: the first demo
whole (process start-up, upload, flight); ``demo_flight_sim_s`` / ``demo_flight_wall_s``: its
mission's two parts; ``demo_ok``: every demo's verdict.
"""
from __future__ import annotations

import statistics
import tempfile

from slung_sitl.demo import fly_mission


def demo_run(min_wall_s: float = 10.0, first_seed: int = 0) -> tuple[float, list[dict]]:
    """(sim s per wall s of the missions, the demos' results) of one run."""
    results, sim, wall, seed = [], 0.0, 0.0, first_seed
    while wall < min_wall_s or not results:
        with tempfile.TemporaryDirectory() as d:
            res = fly_mission(out_dir=d, quiet=True, seed=seed)
        results.append(res)
        seed += 1
        fw, fs = res["flight_wall_s"], res["flight_sim_s"]
        if not (fw and fs):
            break
        sim, wall = sim + fs, wall + fw
    return (sim / wall if wall else 0.0), results


def bench_demo(quick: bool = False) -> dict:
    runs = [demo_run(0.0)] if quick else [demo_run(10.0, 100 * k) for k in range(3)]
    first = runs[0][1][0]
    fw, fs = first["flight_wall_s"], first["flight_sim_s"]
    rtfs = [r for r, _ in runs]
    return {"demo_rtf": round(statistics.median(rtfs), 1), "demo_rtf_min": round(min(rtfs), 1),
            "demo_rtf_max": round(max(rtfs), 1), "demo_runs": len(runs),
            "demo_flights": sum(len(res) for _, res in runs),
            "demo_wall_s": round(first["wall_s"], 2),
            "demo_flight_sim_s": round(fs, 1) if fs else None, "demo_flight_wall_s": round(fw, 2) if fw else None,
            "demo_ok": all(res["ok"] for _, rs in runs for res in rs)}
