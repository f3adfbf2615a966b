"""The control loop runs k ticks per call (the vehicle advances in navigation periods, the pacing loop
in whatever its wall clock allows): the flight must not depend on how the time is cut. The same flight
advanced tick by tick and in uneven chunks gives the same numbers bit for bit (plant state, estimate,
controller output and state, shaper, telemetry), through arming, idle, take-off, a controller switch
(to a controller that was never prepared: its observers are discretised mid-chunk), sensor latency
and ideal sensors."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle

CHUNKS = (0.02, 0.02, 0.006, 0.014, 0.002, 0.018, 0.04, 0.1, 0.012, 0.008)


def _snapshot(v):
    lp = v.loop
    est, out = lp.estimate, lp.last_output
    parts = [lp.state.as_array(), [lp.t], est.vector(), lp.volts, v.shaper.vector]
    parts += [c.S for c in lp.controller.controllers]
    parts += [np.full(11, math.nan) if out is None else np.concatenate([out.voltages, out.U, out.attitude_d])]
    return np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts]), repr(dataclasses.asdict(v.telemetry()))


def _fly(chunks, controller="pid", sensors=None, switch_to=None):
    """Boot, arm (idle on the ground), take off, a hop with yaw, a switch; snapshots every 0.2 s."""
    v = build_vehicle(controller=controller)
    s = v.loop.sensors
    if sensors == "ideal":
        s.cfg = replace(type(s.cfg).ideal(), report_payload=False, report_rotors=False)
    elif sensors is not None:
        s.cfg = replace(s.cfg, latency=int(sensors[7:]), battery_every=3)
    snaps, i = [], 0

    def until(t_end):
        nonlocal i
        while v.time_s < t_end - 1e-9:
            v.advance(min(chunks[i % len(chunks)], t_end - v.time_s))
            i += 1
        snaps.append(_snapshot(v))

    until(1.2)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    until(1.6)
    assert v.flight.phase == "idle" and v.landed
    assert v.takeoff(1.5).ok
    for k in range(10):
        until(2.0 + 0.2 * k)
    assert v.set_position_target(PositionTarget(pos_enu=(1.0, 0.5, v.home[2] + 1.5), yaw=0.3)).ok
    if switch_to is not None:
        v.params.set("CTRL_TYPE", switch_to)
    for k in range(10):
        until(4.0 + 0.2 * k)
    return v, snaps


def _assert_same(a, b):
    (va, sa), (vb, sb) = a, b
    assert len(sa) == len(sb)
    for k, ((xa, ta), (xb, tb)) in enumerate(zip(sa, sb)):
        assert np.array_equal(xa, xb, equal_nan=True), f"snapshot {k}: differs at {np.flatnonzero(xa != xb)[:5]}"
        assert ta == tb, f"snapshot {k}: telemetry differs"


@pytest.mark.parametrize("controller,switch_to", [("pid", None), ("adrc", None), ("pid", 1), ("adrc", 0)])
def test_tick_by_tick_equals_chunks(controller, switch_to):
    one = _fly((0.002,), controller, switch_to=switch_to)
    many = _fly(CHUNKS, controller, switch_to=switch_to)
    _assert_same(one, many)
    if switch_to is not None:
        sw = many[0].loop.controller.switches
        assert [n for _, n in sw] == [("PID", "ADRC")[switch_to]] and sw == one[0].loop.controller.switches


@pytest.mark.parametrize("sensors", ["ideal", "latency0", "latency3"])
def test_tick_by_tick_equals_chunks_sensor_variants(sensors):
    _assert_same(_fly((0.002,), "pid", sensors), _fly(CHUNKS, "pid", sensors))


def test_one_noise_draw_equals_k_draws():
    """The loop draws the sensors' noise of k ticks at once: the same stream and end state as k draws."""
    for seed in range(5):
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        one = b.normal(0.0, 1.0, 13 * 10)
        assert np.array_equal(np.concatenate([a.normal(0.0, 1.0, 13) for _ in range(10)]), one)
        assert a.bit_generator.state == b.bit_generator.state


def test_the_chunks_are_flown_in_one_call_each():
    """Each advance of a navigation period is one kernel call, not one per tick (the navigation watch
    off: a watched climb runs several periods in one call, tests/autopilot/test_watched_periods.py)."""
    import autopilot.loop as L

    calls = []
    real = L.ticks

    def counting(*a):
        calls.append(a[1] - a[0])
        return real(*a)

    v = build_vehicle(controller="adrc")
    v.watch_periods = False
    v.advance(1.3)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(2.0).ok
    v.advance(0.1)
    L.ticks = counting
    try:
        v.advance(1.0)
    finally:
        L.ticks = real
    assert len(calls) == 50 and all(c == 10 for c in calls)
