"""How many vehicles hold real time (``slung-sitl bench --only fleet``; docs/performance.md).

A :class:`slung_sitl.fleet.Fleet` of N vehicles in this process (one loop, speed-up 1), all behind one
UDP port streaming at their default rates to a reading sink in its own process, each hovering at
5 m in GUIDED (taken there through the vehicle API before the clock starts). N climbs the ladder
``LADDER``; at each rung every vehicle's sim/wall over ``seconds`` of wall time must be >= 0.98.

``fleet_realtime_max``: the largest N that held; ``fleet_cpu_pct_per_vehicle``: this process's CPU
time per wall second per vehicle at that N (percent of one core); ``fleet_ladder``: every rung's
N -> lowest sim/wall.
"""
from __future__ import annotations

import tempfile
import time

from autopilot.modes import Mode
from slung_sitl.bench.stack import _Sink
from slung_sitl.fleet import Fleet

LADDER = (5, 10, 15, 20, 25, 30, 40, 50, 60, 80)
HOLD = 0.98


def hover(v) -> None:
    """GUIDED, arm, take off to 5 m and fly 10 s of sim time: hovering (the benchmarks' flying case)."""
    if not (v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok):
        raise RuntimeError("take-off refused")
    v.advance(10.0)


def measure_fleet(n: int, seconds: float = 10.0, port: int = 0) -> tuple[float, float]:
    """(lowest sim/wall of the N vehicles, CPU % per vehicle) over ``seconds`` of wall time."""
    with tempfile.TemporaryDirectory() as d:
        fleet = Fleet(n, outs=[("127.0.0.1", port)], shared_port=True, state_dir=d, reports=False)
        try:
            for v in fleet.vehicles:
                v.advance(1.0)
                hover(v)
            fleet.run_until(timeout_wall=1.0)                 # the schedules start
            s0 = [v.time_s for v in fleet.vehicles]
            c0, w0 = time.process_time(), time.monotonic()
            fleet.run_until(timeout_wall=seconds)
            wall, cpu = time.monotonic() - w0, time.process_time() - c0
            low = min((v.time_s - s) / wall for v, s in zip(fleet.vehicles, s0))
        finally:
            fleet.close()
    return low, 100.0 * cpu / wall / n


def bench_fleet(quick: bool = False) -> dict:
    sink = _Sink()
    best, per_vehicle, ladder = 0, None, {}
    try:
        for n in LADDER[:3] if quick else LADDER:
            low, pct = measure_fleet(n, 5.0 if quick else 10.0, sink.port)
            ladder[n] = round(low, 4)
            if low < HOLD:
                break
            best, per_vehicle = n, round(pct, 2)
    finally:
        sink.close()
    return {"fleet_realtime_max": best, "fleet_cpu_pct_per_vehicle": per_vehicle, "fleet_ladder": ladder}
