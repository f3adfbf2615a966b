"""With no input from a GCS, the same seed gives the same flight at any speed-up."""
from __future__ import annotations

import numpy as np

from autopilot.modes import Mode
from autopilot.interface import PositionTarget
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from slung_sitl.testing import free_port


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
    v.advance(12.0 - v.time_s)          # whole control ticks up to exactly t = 12 s
    assert abs(v.time_s - 12.0) < 1e-9
    return v.loop.state.as_array()


def test_same_seed_same_flight_at_any_speedup():
    a = _flight(4.0)
    b = _flight("max")
    assert np.array_equal(a, b)
