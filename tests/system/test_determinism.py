"""With no input from a GCS, the same seed gives the same flight at any speed-up."""
from __future__ import annotations

import numpy as np

from autopilot.modes import Mode
from autopilot.interface import PositionTarget
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from slung_sitl.testing import free_port


END_S = 30.0


def _flight(speedup, seed=5):
    v = build_vehicle(controller="adrc", seed=seed)
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(3.0).ok
    v.advance(3.0)
    v.set_position_target(PositionTarget(pos_enu=(4.0, 2.0, 3.0 + v.home[2])))
    r = Runner(v, speedup=speedup, outs=[("127.0.0.1", free_port())])
    try:
        assert r.run_until(lambda: v.time_s >= 6.0, timeout_wall=60)   # paced (or not) and streaming
    finally:
        r.close()
    # flat out, a wake advances for SERVICE_PERIOD_S of wall time whatever the predicate: ~8 sim s at
    # ~400x, so the flights are compared well past where the runner may have stopped
    assert v.time_s < END_S, f"the runner ran to {v.time_s:.1f} s"
    v.advance(END_S - v.time_s)         # whole control ticks up to exactly END_S
    assert abs(v.time_s - END_S) < 1e-9
    return v.loop.state.as_array()


def test_same_seed_same_flight_at_any_speedup():
    a = _flight(4.0)
    b = _flight("max")
    assert np.array_equal(a, b)
