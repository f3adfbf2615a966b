"""Tune both controllers the same way: one cost over the same scenarios, minimised by Nelder-Mead
in log-gain space from the physics-based starting gains, with the same evaluation budget.

    .venv/bin/python -m slung_sitl.experiments.tuning --controller both --maxfev 120 --workers 2 --out tuning.json

Not part of the test run (minutes of CPU). docs/control.md ("Tuning") describes the cost and
records the result; the defaults in ``autopilot/control/params.py`` are its output, rounded.

Cost of one scenario (sim time only, 500 Hz control, ideal sensors):
  sum over axes of IAE(e_axis)/s_axis  (s = step size, or 0.1 m / 0.1 rad for held axes)
  + 5 * integral(swing^2)  (rad^2 s)  + 1e-3 * integral(sum_i (V_i - mean V)^2) (V^2 s, differential effort)
  + 1e3 (+ the time left) if it diverges (error > 3 m, tilt > 1.2 rad, non-finite).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from autopilot.control import Sensors, Setpoint, make_controller
from autopilot.control.params import defaults
from autopilot.loop import ControlLoop
from mission.fileio import atomic_write_text
from physics import Plant, PlantParams

# (name, environment, fill volume m^3, set-point kwargs, duration s)
SCENARIOS = [
    ("step_xyz_yaw", "calm", 0.0, dict(pos=(1.0, 0.5, 2.5), yaw=0.8), 6.0),
    ("heavy_thesis", "thesis", 0.4e-3, dict(pos=(-0.5, 0.5, 2.0)), 6.0),
    ("attitude", "calm", 0.0, dict(pos=(0.0, 0.0, 2.0), attitude=(0.15, 0.0)), 2.0),
    ("wind_hold", "thesis", 0.0, dict(pos=(0.0, 0.0, 2.0)), 10.0),
]

PID_KEYS = [("PID_P_ROLL", "PID_P_PITCH"), ("PID_I_ROLL", "PID_I_PITCH"), ("PID_D_ROLL", "PID_D_PITCH"),
            ("PID_P_YAW",), ("PID_I_YAW",), ("PID_D_YAW",), ("PID_P_Z",), ("PID_I_Z",), ("PID_D_Z",),
            ("PID_P_XY",), ("PID_I_XY",), ("PID_D_XY",)]
ADRC_KEYS = [("ADRC_K1_RP",), ("ADRC_K2_RP",), ("ADRC_TD_RP",), ("ADRC_W0_RP",), ("ADRC_K1_YAW",),
             ("ADRC_K2_YAW",), ("ADRC_W0_YAW",), ("ADRC_K1_Z",), ("ADRC_K2_Z",), ("ADRC_W0_Z",),
             ("ADRC_P_XY",), ("ADRC_I_XY",), ("ADRC_D_XY",)]
TD_FLOOR = 0.02  # Td is optimised as log(Td + TD_FLOOR)


def scenario_cost(kind: str, gains: dict, scenario) -> float:
    """The cost (module docstring) of one scenario flown by controller ``kind`` with ``gains``
    (parameter names -> values; the others at their defaults)."""
    name, env, fill, spkw, dur = scenario
    plant = Plant(PlantParams.from_seed(), environment=env)
    ctrl = make_controller(kind, **gains)
    h = ControlLoop(plant, ctrl, Sensors(plant))
    s0, v0 = plant.trim_hover((0.0, 0.0, 2.0), fill_volume=fill)
    h.reset(s0, volts=v0)
    kw = dict(spkw)
    pos_d = np.array(kw.pop("pos"), dtype=float)
    sp = Setpoint(pos=pos_d, **kw)
    att = kw.get("attitude")
    yaw_d = kw.get("yaw", 0.0)
    step = pos_d - s0.pos
    scale = np.where(np.abs(step) > 1e-9, np.abs(step), 0.1)
    ysc = abs(yaw_d) if abs(yaw_d) > 1e-9 else 0.1
    dt = h.dt
    n = int(round(dur / dt))
    J = 0.0
    for k in range(n):
        h.tick(sp)
        s = h.state
        pos, eul = s.pos, s.euler
        if att is not None:  # X/Y free: score attitude, Z and yaw
            e_att = abs(eul[0] - att[0]) / 0.15 + abs(eul[1] - att[1]) / 0.1
            e = e_att + abs(pos[2] - pos_d[2]) / scale[2]
            bad = abs(pos[2] - pos_d[2]) > 3.0
        else:
            err = np.abs(pos - pos_d)
            e = float(np.sum(err / scale))
            bad = bool(err.max() > 3.0)
        e += abs(math.remainder(eul[2] - yaw_d, 2 * math.pi)) / ysc
        lp = s.load_pos
        d = lp - pos
        sw2 = (d[0] ** 2 + d[1] ** 2) / max(d[2] ** 2, 1e-6)   # tan^2 of the swing angle
        v = h.last_output.voltages
        J += dt * (e + 5.0 * sw2 + 1e-3 * float(np.sum((v - v.mean()) ** 2)))
        if bad or not np.isfinite(e) or max(abs(eul[0]), abs(eul[1])) > 1.2:
            return J + 1e3 + (n - k) * dt * 100.0
    return J


def total_cost(kind: str, gains: dict) -> float:
    """The sum of the scenarios' costs."""
    return sum(scenario_cost(kind, gains, sc) for sc in SCENARIOS)


def _vector_to_gains(kind: str, x) -> dict:
    keys = PID_KEYS if kind == "PID" else ADRC_KEYS
    out = {}
    for xi, group in zip(x, keys):
        for k in group:
            if k.startswith("ADRC_TD"):
                out[k] = max(0.0, math.exp(xi) - TD_FLOOR)
            else:
                out[k] = math.exp(xi)
    return out


def _gains_to_vector(kind: str, base: dict):
    keys = PID_KEYS if kind == "PID" else ADRC_KEYS
    x = []
    for group in keys:
        k = group[0]
        x.append(math.log(base[k] + TD_FLOOR) if k.startswith("ADRC_TD") else math.log(max(base[k], 1e-4)))
    return np.array(x)


def _eval(args):
    kind, g = args
    try:
        return total_cost(kind, g)
    except Exception:  # pragma: no cover - a numerical blow-up is a bad point, not a crash
        return 1e6


def tune(kind: str, maxfev: int = 120, workers: int = 1, log=print, start: dict | None = None) -> dict:
    """Nelder-Mead over log-gains from the defaults (or ``start``); the initial simplex is
    evaluated in ``workers`` processes. Returns the best gains, their cost and each scenario's."""
    base = defaults()
    base.update(start or {})
    x0 = _gains_to_vector(kind, base)
    cache: dict[tuple, float] = {}
    pool = ProcessPoolExecutor(workers) if workers > 1 else None
    best = [math.inf, None]

    def f(x):
        key = tuple(np.round(x, 6))
        if key not in cache:
            cache[key] = _eval((kind, _vector_to_gains(kind, x)))
            if cache[key] < best[0]:
                best[0], best[1] = cache[key], x.copy()
                log(f"  {kind} eval {len(cache):4d}: cost {cache[key]:.4f}")
        return cache[key]

    # initial simplex evaluated in parallel (the most parallel part of Nelder-Mead)
    step = 0.35
    simplex = [x0] + [x0 + step * np.eye(len(x0))[i] for i in range(len(x0))]
    if pool:
        vals = list(pool.map(_eval, [(kind, _vector_to_gains(kind, s)) for s in simplex]))
        for s, v in zip(simplex, vals):
            cache[tuple(np.round(s, 6))] = v
            if v < best[0]:
                best[0], best[1] = v, s.copy()
    c0 = f(x0)
    log(f"{kind}: start cost {c0:.4f}")
    res = minimize(f, x0, method="Nelder-Mead",
                   options=dict(maxfev=maxfev, initial_simplex=np.array(simplex), xatol=0.02, fatol=1e-3))
    if pool:
        pool.shutdown()
    g = _vector_to_gains(kind, best[1])
    log(f"{kind}: final cost {best[0]:.4f} after {len(cache)} evaluations")
    return {"controller": kind, "start_cost": c0, "cost": best[0], "evaluations": len(cache), "gains": g,
            "scenario_costs": {sc[0]: scenario_cost(kind, g, sc) for sc in SCENARIOS}}


def load_start(path: str) -> dict:
    """The gains of a previous run's JSON (a list of results with ``gains``), merged; ``ValueError``
    naming the file and what is wrong with it."""
    try:
        runs = json.loads(Path(path).read_text())
    except OSError as e:
        raise ValueError(f"--start {path}: cannot read it ({e.strerror})") from None
    except ValueError as e:
        raise ValueError(f"--start {path}: not valid JSON ({e})") from None
    start: dict = {}
    if not isinstance(runs, list) or not all(isinstance(r, dict) and isinstance(r.get("gains"), dict) for r in runs):
        raise ValueError(f"--start {path}: expected a list of results with 'gains' (what this tool writes)")
    for r in runs:
        start.update(r["gains"])
    return start


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", choices=["PID", "ADRC", "both"], default="both")
    ap.add_argument("--maxfev", type=int, default=120)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default="tuning.json")
    ap.add_argument("--start", help="JSON from a previous run: continue from its gains")
    a = ap.parse_args(argv)
    if a.maxfev < 1 or a.workers < 1:
        ap.error("--maxfev and --workers must be >= 1")
    kinds = ["PID", "ADRC"] if a.controller.lower() == "both" else [a.controller.upper()]
    try:
        start = load_start(a.start) if a.start else {}
    except ValueError as e:
        print(f"tuning: {e}", file=sys.stderr)
        return 2
    results = [tune(k, a.maxfev, a.workers, start=start) for k in kinds]
    atomic_write_text(a.out, json.dumps(results, indent=1))
    for r in results:
        print(r["controller"], f"{r['start_cost']:.3f} -> {r['cost']:.3f}", json.dumps(
            {k: round(v, 4) for k, v in r["gains"].items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
