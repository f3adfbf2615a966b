"""Recorded reference flights: the same code paths must give the same numbers, bit for bit, across a
refactor. Each flight is driven through the public vehicle API (``advance``, modes, arming, targets,
missions, parameters) with uneven ``advance`` steps; after every step the public observables are hashed:

* **behaviour** (the plant state, the estimate, the last controller output) into one chain, whose
  checkpoints (every 50 steps) locate a divergence;
* **telemetry**, each field of the snapshot into a chain of its own (enums by value), so that a new
  telemetry field is reported as new and re-records nothing; a field that disappears or differs fails.

``tests/data/reference_flights.json`` holds, per flight, the behaviour chain's checkpoints and final
hash and the telemetry fields' final hashes.

    python tests/system/reference_flights.py record [NAME ...]    # rewrite the JSON (a deliberate change)
    python tests/system/reference_flights.py compare [NAME ...]   # exit 1 on the first divergence

``tests/system/test_reference_flights.py`` flies the short ones in ``make test``; the long ones run under
``-m slow`` and by hand before and after every change that must keep behaviour.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sys
import tempfile
import time
from enum import Enum
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data" / "reference_flights.json"
EVERY = 50
# advance() step sizes cycled through: whole navigation periods, partial ones, several at once
STEPS = (0.02, 0.02, 0.006, 0.014, 0.002, 0.018, 0.04, 0.1, 0.012, 0.008)


def _api():
    """The vehicle-building entry points (one place to adapt when they move)."""
    from autopilot.modes import Mode
    from autopilot.interface import PositionTarget
    from autopilot.sitl import build_vehicle
    from mission.builtin import builtin_mission_items

    return build_vehicle, Mode, PositionTarget, builtin_mission_items


def _f64(parts) -> bytes:
    out = []
    for p in parts:
        if p is None:
            out.append(np.array([math.nan]))
        else:
            out.append(np.asarray(p, dtype=np.float64).ravel())
    return np.concatenate(out).tobytes()


def observe(v) -> bytes:
    """The behaviour of vehicle ``v`` as bytes: plant state, estimate, last controller output."""
    from physics import layout as Lx

    lp = v.loop
    est = lp.estimate
    out = lp.last_output
    x = lp.state.as_array()
    if not lp.plant.params.winch_enabled:     # no winch: its state entries are not the plant's (all recorded
        x = x[:Lx.WINCH_FIRST]                # flights have none); with one they are hashed with the rest
    parts = [[lp.state.t], x,
             [est.t], est.pos, est.vel, est.euler, est.omega, [est.battery_voltage],
             [math.nan if est.payload_mass is None else est.payload_mass], est.rotor_speeds]
    parts += [None] * 3 if out is None else [out.voltages, out.U, out.attitude_d]
    return _f64(parts)


def canonical(value) -> bytes:
    """A telemetry value as bytes that do not depend on how it is typed: an enum by its value, a number
    as float64, a string as UTF-8, sequences and mappings element by element."""
    if isinstance(value, Enum):
        value = value.value
    if value is None:
        return b"N"
    if isinstance(value, str):
        return b"s" + len(value).to_bytes(4, "little") + value.encode()
    if isinstance(value, (bool, int, float, np.integer, np.floating)):
        return b"f" + np.float64(value).tobytes()
    if isinstance(value, dict):
        return b"d" + b"".join(canonical(k) + canonical(value[k]) for k in sorted(value, key=str))
    if isinstance(value, (tuple, list, set, frozenset, np.ndarray)):
        items = sorted(value, key=str) if isinstance(value, (set, frozenset)) else list(value)
        return b"t" + len(items).to_bytes(4, "little") + b"".join(canonical(x) for x in items)
    raise TypeError(f"telemetry value {value!r} of type {type(value).__name__} has no canonical form")


def telemetry_fields(v) -> dict[str, bytes]:
    tel = v.telemetry()
    return {f.name: canonical(getattr(tel, f.name)) for f in dataclasses.fields(tel)}


class Chain:
    def __init__(self, v):
        self.v = v
        self.h = hashlib.sha256()
        self.tel: dict[str, "hashlib._Hash"] = {}
        self.checkpoints: list[str] = []
        self.steps = 0

    def step(self):
        self.v.advance(STEPS[self.steps % len(STEPS)])
        self.steps += 1
        self.h.update(observe(self.v))
        for name, b in telemetry_fields(self.v).items():
            h = self.tel.get(name)
            if h is None:
                h = self.tel[name] = hashlib.sha256()
                h.update(self.steps.to_bytes(4, "little"))    # (a field that appears later differs)
            h.update(b)
        if self.steps % EVERY == 0:
            self.checkpoints.append(self.h.hexdigest()[:16])

    def until(self, pred, limit_s):
        end = self.v.time_s + limit_s
        while self.v.time_s < end:
            self.step()
            if pred():
                return True
        return False

    def result(self) -> dict:
        return {"steps": self.steps, "sim_s": round(self.v.time_s, 6), "final": self.h.hexdigest()[:16],
                "checkpoints": self.checkpoints,
                "telemetry": {k: h.hexdigest()[:16] for k, h in sorted(self.tel.items())}}


def _config(text: str) -> str:
    f = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False)
    f.write(text)
    f.close()
    return f.name


def _vehicle(controller, config_text=None, seed=0):
    build_vehicle, *_ = _api()
    return build_vehicle(config_path=_config(config_text) if config_text else None, controller=controller,
                         seed=seed)


def fly_square(controller="adrc", leg=10.0, legs=4, switch_to=None, config_text=None, alt_hold=False):
    """GUIDED take-off to 5 m, ``legs`` legs of a square, land. ``switch_to`` sets CTRL_TYPE after the
    take-off and back on the second leg; ``alt_hold`` hovers 3 s in ALT_HOLD before landing."""
    _, Mode, PositionTarget, _ = _api()
    v = _vehicle(controller, config_text)
    r = Chain(v)
    r.until(lambda: False, 1.3)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    r.until(lambda: False, 0.3)                 # armed, landed: idle voltage
    assert v.takeoff(5.0).ok
    r.until(lambda: v.telemetry().landed_state.value == "IN_AIR", 20.0)
    r.until(lambda: False, 4.0)
    home = v.home
    corners = [(leg, 0.0), (leg, leg), (0.0, leg), (0.0, 0.0)]
    for k in range(legs):
        if switch_to is not None and k in (0, 1):
            v.params.set("CTRL_TYPE", switch_to if k == 0 else 1 - switch_to)
        x, y = corners[k % 4]
        goal = (home[0] + x, home[1] + y, home[2] + 5.0)
        assert v.set_position_target(PositionTarget(pos_enu=goal, yaw=0.2 * k)).ok
        r.until(lambda: math.dist(v.telemetry().pos_enu, goal) < 0.2, 20.0)
        r.until(lambda: False, 1.0)
    if alt_hold:
        assert v.set_mode(Mode.ALT_HOLD).ok
        r.until(lambda: False, 3.0)
        assert v.set_mode(Mode.GUIDED).ok
        r.until(lambda: False, 1.0)
    assert v.land().ok
    r.until(lambda: not v.armed, 30.0)
    r.until(lambda: False, 0.5)
    return r


def fly_mission(controller="adrc", limit_s=300.0):
    _, Mode, _, builtin_mission_items = _api()
    v = _vehicle(controller)
    r = Chain(v)
    r.until(lambda: False, 1.5)
    assert v.set_mission(builtin_mission_items()).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.mission_start().ok
    r.until(lambda: not v.armed, limit_s)
    return r


def fly_rtl_failsafe(controller="pid"):
    """Take-off, fly out, GCS link lost (FS_GCS_ENABLE 1) -> RTL home and land."""
    _, Mode, PositionTarget, _ = _api()
    v = _vehicle(controller)
    r = Chain(v)
    r.until(lambda: False, 1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    r.until(lambda: False, 6.0)
    v.gcs_heartbeat(255)
    assert v.set_position_target(PositionTarget(pos_enu=(v.home[0] + 8.0, v.home[1] - 3.0, v.home[2] + 4.0))).ok
    r.until(lambda: False, 6.0)
    v.gcs_link_lost()
    r.until(lambda: not v.armed, 90.0)
    return r


def _experiments():
    """The experiment entry points (one place to adapt when they move): the scenario table and the run."""
    from slung_sitl.experiments.scenarios import SCENARIOS
    from slung_sitl.experiments.simulate import simulate

    return SCENARIOS, simulate


def fly_experiment(name: str, ctrl: str, duration: float) -> dict:
    """One chapter-4 scenario through the experiments' harness (ideal sensors, set-point functions);
    the recorded arrays are hashed in blocks of 100 samples."""
    scenarios, simulate = _experiments()
    rec = simulate(scenarios[name], ctrl, seed=1, duration=duration)
    keys = sorted(k for k, a in rec.items() if isinstance(a, np.ndarray))
    n = len(rec["t"])
    h = hashlib.sha256()
    cps = []
    for i in range(0, n, 100):
        for k in keys:
            a = rec[k]
            h.update(np.ascontiguousarray(a[i:i + 100] if len(a) == n else (a if i == 0 else a[:0]),
                                          dtype=np.float64).tobytes())
        cps.append(h.hexdigest()[:16])
    return {"steps": n, "sim_s": round(float(rec["_t_end"]), 6), "final": h.hexdigest()[:16], "checkpoints": cps}


NOISY = "environment: {preset: thesis, noise: {power: 0.005, sample_time: 0.1}}\n"
LATENCY = "params: {SENS_LATENCY: 3}\n"
IDEAL = ("params: {SENS_GYRO_NOISE: 0, SENS_GYRO_BIAS: 0, SENS_ATT_NOISE: 0, SENS_POS_NOISE: 0, "
         "SENS_VEL_NOISE: 0, SENS_BATT_NOISE: 0, SENS_LATENCY: 0}\n")

# name -> (flight, in the fast suite?)
FLIGHTS = {
    "hop_adrc": (lambda: fly_square("adrc", leg=2.0, legs=1), True),
    "hop_pid": (lambda: fly_square("pid", leg=2.0, legs=1), True),
    "hop_switch": (lambda: fly_square("adrc", leg=2.0, legs=2, switch_to=0), True),
    "hop_noisy_env": (lambda: fly_square("adrc", leg=2.0, legs=1, config_text=NOISY), True),
    "hop_latency3_pid": (lambda: fly_square("pid", leg=2.0, legs=1, config_text=LATENCY), True),
    "hop_ideal_alt_hold": (lambda: fly_square("adrc", leg=2.0, legs=1, config_text=IDEAL, alt_hold=True), True),
    "rtl_failsafe_pid": (lambda: fly_rtl_failsafe("pid"), True),
    "square_adrc": (lambda: fly_square("adrc"), False),
    "square_pid": (lambda: fly_square("pid"), False),
    "switch": (lambda: fly_square("adrc", switch_to=0), False),
    "mission_adrc": (lambda: fly_mission("adrc"), False),
    "exp_4.1_phi0.4_pid": (lambda: fly_experiment("4.1-phi0.4", "PID", 12.0), True),
    "exp_4.1w_phi0.04_adrc": (lambda: fly_experiment("4.1w-phi0.04", "ADRC", 12.0), True),
    "exp_4.2_x0.3_pid": (lambda: fly_experiment("4.2-x0.3", "PID", 15.0), True),
    "exp_4.3_ts0.1_adrc": (lambda: fly_experiment("4.3-ts0.1", "ADRC", 15.0), True),
    "mission_pid": (lambda: fly_mission("pid"), False),
}


def fly(name: str) -> dict:
    r = FLIGHTS[name][0]()
    return r if isinstance(r, dict) else r.result()


def load() -> dict:
    return json.loads(DATA.read_text()) if DATA.exists() else {}


def first_difference(want: dict, got: dict) -> str:
    """'' if ``got`` flies as ``want`` (telemetry fields new in ``got`` are not a difference: see
    :func:`new_fields`), else what differs first."""
    for i, (a, b) in enumerate(zip(want["checkpoints"], got["checkpoints"])):
        if a != b:
            return f"behaviour diverges between step {i * EVERY} and {(i + 1) * EVERY}"
    if (want["steps"], want["sim_s"], want["final"]) != (got["steps"], got["sim_s"], got["final"]):
        return (f"steps {want['steps']} -> {got['steps']}, sim {want['sim_s']} -> {got['sim_s']}, "
                f"final {want['final']} -> {got['final']}")
    wt, gt = want.get("telemetry", {}), got.get("telemetry", {})
    gone = sorted(set(wt) - set(gt))
    if gone:
        return f"telemetry fields gone: {', '.join(gone)}"
    changed = sorted(k for k in wt if wt[k] != gt[k])
    if changed:
        return f"telemetry fields differ: {', '.join(changed)}"
    return ""


def new_fields(want: dict, got: dict) -> list[str]:
    """Telemetry fields ``got`` has and the recording has not (new: recorded at the next record)."""
    return sorted(set(got.get("telemetry", {})) - set(want.get("telemetry", {})))


def _main(argv) -> int:
    cmd, names = argv[0], argv[1:] or list(FLIGHTS)
    ref = load()
    ok = True
    for name in names:
        t0 = time.perf_counter()
        res = fly(name)
        wall = time.perf_counter() - t0
        if cmd == "record":
            ref[name] = res
            print(f"{name}: recorded {res['steps']} steps, sim {res['sim_s']:.1f} s, wall {wall:.1f} s")
        else:
            diff = first_difference(ref.get(name, {"checkpoints": [], "steps": 0, "sim_s": 0, "final": ""}), res)
            ok &= not diff
            new = new_fields(ref.get(name, {}), res)
            print(f"{name}: {'IDENTICAL' if not diff else 'DIFFERS: ' + diff} ({res['steps']} steps, "
                  f"sim {res['sim_s']:.1f} s, wall {wall:.1f} s)" + (f"; new telemetry fields: {', '.join(new)}"
                                                                      if new else ""))
    if cmd == "record":
        DATA.parent.mkdir(parents=True, exist_ok=True)
        DATA.write_text(json.dumps(ref, indent=1, sort_keys=True) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    sys.exit(_main(sys.argv[1:]))
