"""The fused inner loop (``autopilot.fastloop``: all control ticks of a navigation period in one numba
call) against the per-tick path (``VehicleLoop.fused = False``): the same flights must give the same
numbers bit for bit (plant state, estimate, controller state, shaper, voltages, telemetry) at every
step, for both controllers, a controller switch in flight, a mission and uneven ``advance`` steps.

``python tests/system/test_fastloop_equivalence.py record DIR`` / ``compare DIR`` save and check the
long reference flights (GUIDED square and built-in sampling mission, both controllers, switch) across
code versions.
"""
from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

from autopilot.modes import Mode
from autopilot.interface import PositionTarget
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items

# advance() step sizes cycled through: whole navigation periods, partial ones, several at once
STEPS = (0.02, 0.02, 0.006, 0.014, 0.002, 0.018, 0.04, 0.1, 0.012, 0.008)


def _snapshot(v) -> tuple[np.ndarray, str]:
    lp = v.loop
    est = lp.estimate
    ctrl = lp.controller
    parts = [lp.state.as_array(), [lp.t, float(lp._k), float(v._ticks), float(lp.sensors._k)],
             est._flat, [est.t, float(est.battery_voltage),
                         math.nan if est.payload_mass is None else est.payload_mass],
             est.rotor_speeds, lp._volts, v.shaper._s,
             [float(ctrl.active), float(ctrl._want)]]
    for c in ctrl.ctrls.values():
        parts += [c._S, c._G, c._SP]
    out = lp.last_output
    parts += [np.full(11, math.nan) if out is None else np.concatenate([out.voltages, out.U, out.attitude_d])]
    parts += [[np.nan if e is None else e.t for e in lp.sensors._queue]]
    arr = np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts])
    tel = repr(dataclasses.asdict(v.telemetry()))
    return arr, tel


class _Rec:
    def __init__(self, v):
        self.v = v
        self.rows: list[np.ndarray] = []
        self.tels: list[str] = []
        self._i = 0

    def step(self):
        self.v.advance(STEPS[self._i % len(STEPS)])
        self._i += 1
        a, t = _snapshot(self.v)
        self.rows.append(a)
        self.tels.append(t)

    def until(self, pred, limit_s):
        end = self.v.time_s + limit_s
        while self.v.time_s < end:
            self.step()
            if pred():
                return True
        return False


def _vehicle(controller, fused):
    v = build_vehicle(controller=controller)
    v.loop.fused = fused
    return v


def fly_square(controller="adrc", fused=True, leg=10.0, legs=4, switch_to=None):
    """GUIDED take-off to 5 m, ``legs`` legs of a square, land; ``switch_to`` sets CTRL_TYPE after
    the take-off and again (back) on the second leg."""
    v = _vehicle(controller, fused)
    r = _Rec(v)
    r.until(lambda: False, 1.3)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok
    r.until(lambda: v.flight.phase == "hold", 20.0)
    home = v.home
    corners = [(leg, 0.0), (leg, leg), (0.0, leg), (0.0, 0.0)]
    for k in range(legs):
        if switch_to is not None and k in (0, 1):
            v.params.set("CTRL_TYPE", switch_to if k == 0 else 1 - switch_to)
        x, y = corners[k % 4]
        goal = (home[0] + x, home[1] + y, home[2] + 5.0)
        assert v.set_position_target(PositionTarget(pos_enu=goal)).ok
        r.until(lambda: v.shaper.at_goal(0.05), 20.0)
        r.until(lambda: False, 1.0)
    assert v.land().ok
    r.until(lambda: not v.armed, 30.0)
    r.until(lambda: False, 0.5)
    return r


def fly_mission(controller="adrc", fused=True, limit_s=300.0):
    v = _vehicle(controller, fused)
    r = _Rec(v)
    r.until(lambda: False, 1.5)
    assert v.set_mission(builtin_mission_items()).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.mission_start().ok
    r.until(lambda: not v.armed, limit_s)
    return r


def _assert_same(a: _Rec, b: _Rec):
    assert len(a.rows) == len(b.rows)
    for i, (x, y) in enumerate(zip(a.rows, b.rows)):
        assert np.array_equal(x, y, equal_nan=True), f"step {i}: first difference at {np.flatnonzero(~((x == y) | (np.isnan(x) & np.isnan(y))))[:5]}"
    assert a.tels == b.tels


# ---- tests: short flights, fused vs per-tick in the same code ------------------------------------

@pytest.mark.parametrize("controller", ["adrc", "pid"])
def test_fused_equals_per_tick_short_square(controller):
    ref = fly_square(controller, fused=False, leg=2.0, legs=1)
    new = fly_square(controller, fused=True, leg=2.0, legs=1)
    _assert_same(ref, new)


def test_fused_equals_per_tick_controller_switch():
    ref = fly_square("adrc", fused=False, leg=2.0, legs=2, switch_to=0)
    new = fly_square("adrc", fused=True, leg=2.0, legs=2, switch_to=0)
    assert ref.v.loop.controller.switches and ref.v.loop.controller.switches == new.v.loop.controller.switches
    _assert_same(ref, new)


def _retune_sensors(v, sensors):
    from collections import deque
    from dataclasses import replace

    s = v.loop.sensors
    if sensors == "ideal":
        s.cfg = replace(type(s.cfg).ideal(), report_payload=False, report_rotors=False)
    elif sensors.startswith("latency"):
        s.cfg = replace(s.cfg, latency=int(sensors[7:]), battery_every=3)
        s._queue = deque(maxlen=s.cfg.latency + 1)


@pytest.mark.parametrize("sensors", ["ideal", "latency0", "latency3"])
def test_fused_equals_per_tick_sensor_variants_and_idle(sensors):
    from autopilot import fastloop

    def fly(fused):
        n0 = fastloop.STATS["fused_ticks"]
        v = _vehicle("pid", fused)
        _retune_sensors(v, sensors)
        r = _Rec(v)
        r.until(lambda: False, 1.2)
        assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
        r.until(lambda: False, 0.5)                           # armed, landed, idle voltage
        assert v.flight.phase == "idle" and v.landed
        assert v.takeoff(1.5).ok
        r.until(lambda: v.flight.phase == "hold", 10.0)
        assert v.set_position_target(PositionTarget(pos_enu=(1.0, 0.5, v.home[2] + 1.5), yaw=0.3)).ok
        r.until(lambda: False, 2.0)
        assert (fastloop.STATS["fused_ticks"] - n0 > 0.8 * v._ticks) == fused
        return r

    _assert_same(fly(False), fly(True))


def test_one_noise_draw_equals_k_draws():
    """The fused path draws the sensors' noise of k ticks at once: the same stream and end state."""
    for seed in range(5):
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        one = b.normal(0.0, 1.0, 13 * 10)
        assert np.array_equal(np.concatenate([a.normal(0.0, 1.0, 13) for _ in range(10)]), one)
        assert a.bit_generator.state == b.bit_generator.state


def test_fused_path_is_taken():
    from autopilot import fastloop

    v = _vehicle("adrc", True)
    v.advance(1.3)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(2.0).ok
    n0 = fastloop.STATS["fused_ticks"]
    v.advance(1.0)
    assert fastloop.STATS["fused_ticks"] - n0 >= 450     # all but the first period after arming


# ---- long reference flights across code versions ---------------------------------------------------

SCENARIOS = {
    "square_adrc": lambda: fly_square("adrc"),
    "square_pid": lambda: fly_square("pid"),
    "mission_adrc": lambda: fly_mission("adrc"),
    "mission_pid": lambda: fly_mission("pid"),
    "switch": lambda: fly_square("adrc", switch_to=0),
}


def _main(argv):
    import pickle
    import time
    from pathlib import Path

    cmd, d = argv[0], Path(argv[1])
    d.mkdir(parents=True, exist_ok=True)
    names = argv[2:] or list(SCENARIOS)
    ok = True
    for name in names:
        t0 = time.perf_counter()
        r = SCENARIOS[name]()
        wall = time.perf_counter() - t0
        f = d / f"{name}.pkl"
        if cmd == "record":
            f.write_bytes(pickle.dumps((r.rows, r.tels)))
            print(f"{name}: recorded {len(r.rows)} steps, sim {r.v.time_s:.1f} s, wall {wall:.1f} s")
        else:
            rows, tels = pickle.loads(f.read_bytes())
            same = (len(rows) == len(r.rows) and all(np.array_equal(a, b, equal_nan=True)
                                                       for a, b in zip(rows, r.rows)))
            same_t = tels == r.tels
            ok &= same and same_t
            print(f"{name}: {len(r.rows)} steps, arrays {'IDENTICAL' if same else 'DIFFER'}, telemetry "
                  f"{'IDENTICAL' if same_t else 'DIFFER'}, sim {r.v.time_s:.1f} s, wall {wall:.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
