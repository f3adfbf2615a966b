"""Tune every controller the same way: one cost over the same realistic scenarios, the same loop-margin
constraints, the same optimiser and evaluation budget from the same kind of starts, a fixed seed.

    .venv/bin/python -m slung_sitl.experiments.tuning --controller all --starts 2 --maxfev 40 --seed 11

reproduces the shipped defaults of ``autopilot/control/params.py`` (docs/control.md, "Tuning"): the
command prints them rounded to 3 significant digits, as they are written there. No hand edits after.

Everything is flown and linearised on **the plant the emulator flies** (``--plant flown``, the default:
the embedded default configuration's ``plant:`` section at its 2 ms step, or that of ``--config FILE``;
``slung_sitl.margins.flown_params``); ``--plant seed`` tunes on ``PlantParams.from_seed()`` at 1 kHz
instead (the chapter-4 experiments' plant, what the tuner used before issue 31).

Scenarios (sim time only, 500 Hz control, the emulator's sensor noise and bias with
**10 ms latency** (5 ticks), seeded; the **full canister** 0.617 kg except in ``step``):

* ``transit``: thesis wind, from hover at 2 m; a minimum-jerk move (2, -1) m over 0-3 s with its velocity/acceleration as
  feed-forward, then a 0.3 m minimum-jerk descent over 5-7 s; 10 s.
* ``dipped``: from hover at 0 m with the canister dipped in the pool (surface 0.25 m below the CM), thesis wind and current
  (0.7 m/s), hold over the sample point with a 0.5 rad yaw step at 2 s; 10 s.
* ``step``: the empty canister (0.1 kg), thesis wind, from hover at 2 m a bare step to (1, 0, 2.5) m
  and 0.8 rad of yaw (no feed-forward: what a "go to" without the target shaper asks); 8 s.

Cost per scenario: sum over X, Y, Z of IAE/0.1 m + IAE(yaw)/0.1 rad + 5 integral tan^2(swing)
+ 1e-3 integral sum_i (V_i - mean V)^2 (differential effort), + 1e3 (+ 100 per s left) if it diverges
(error > 3 m, tilt > 1.2 rad, landed or ditched). **Constraint** (penalty 20 per degree / per ms / per dB short):
every loop's phase margin >= 32 deg, delay margin >= 22 ms and gain margin >= 4 dB (the 30 deg / 20 ms /
3 dB of the requirement, tests/autopilot/test_control_margins.py, plus a little) at 1 tick of latency, canister empty and full, on the tuned plant, with the anti-swing gains of
``slung_sitl.margins.SWINGS`` (the vehicle's default, 0); an unstable linearised loop costs 1e4.

Optimiser: Nelder-Mead over the logarithms of the gains (T_d as log(T_d + 0.02)), ``--starts`` starts
(the first from ``START``, a physics-based design per controller, the others drawn around it, sigma 0.5 in
log, from ``numpy.random.default_rng(seed)``), ``--maxfev`` evaluations each, initial simplex +-0.35.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from autopilot.control import SensorConfig, Sensors, Setpoint, make_controller, table
from autopilot.control.params import defaults
from autopilot.loop import ControlLoop
from mission.fileio import atomic_write_text
from physics import Environment, Plant, box_water
from physics.environment import THESIS_CURRENT, THESIS_WIND
from slung_sitl import margins as M
from slung_sitl.experiments.scenarios import min_jerk

LATENCY_TICKS = 5          # 10 ms at 500 Hz
PM_MIN, DM_MIN, GM_MIN = 32.0, 0.022, 4.0      # deg, s, dB (the requirement: 30 deg, 20 ms, 3 dB)
MARGIN_LOOPS = ("Z", "roll", "yaw", "X")     # pitch and Y are the same as roll and X by symmetry
EVERY = 5                  # ticks per cost sample

KEYS = {
    "PID": [("PID_P_ROLL", "PID_P_PITCH"), ("PID_I_ROLL", "PID_I_PITCH"), ("PID_D_ROLL", "PID_D_PITCH"),
            ("PID_P_YAW",), ("PID_I_YAW",), ("PID_D_YAW",), ("PID_P_Z",), ("PID_I_Z",), ("PID_D_Z",),
            ("PID_P_XY",), ("PID_I_XY",), ("PID_D_XY",)],
    "ADRC": [("ADRC_K1_RP",), ("ADRC_K2_RP",), ("ADRC_TD_RP",), ("ADRC_W0_RP",), ("ADRC_K1_YAW",),
             ("ADRC_K2_YAW",), ("ADRC_W0_YAW",), ("ADRC_K1_Z",), ("ADRC_K2_Z",), ("ADRC_W0_Z",),
             ("ADRC_P_XY",), ("ADRC_I_XY",), ("ADRC_D_XY",)],
}
TD_FLOOR = 0.02

#: the first start of every run, the same whatever the parameter table holds now (so that the command
#: reproduces its result), each a physics-based design that meets the margin constraint or nearly:
#: the PID's gains shipped before this tuner (PM 32 deg, DM 31 ms); the PD-ADRC's by pole placement
#: below the 44 ms rotor lag (k1 10, k2 2, w0 25 roll/pitch, k1 5, w0 20 yaw: the observer's
#: disturbance-cancelling loop crosses over near w0 and passes through the lag; its previous
#: k1 120 / w0 73 had PM 7 deg); the LQR's Bryson weights (the parameter table's).
START = {
    "PID_P_ROLL": 0.852, "PID_I_ROLL": 1.35, "PID_D_ROLL": 0.162, "PID_P_YAW": 0.765, "PID_I_YAW": 1.04,
    "PID_D_YAW": 0.042, "PID_P_Z": 13.9, "PID_I_Z": 21.1, "PID_D_Z": 4.28, "PID_P_XY": 4.0, "PID_I_XY": 0.15,
    "PID_D_XY": 2.21,
    "ADRC_K1_RP": 10.0, "ADRC_K2_RP": 2.0, "ADRC_TD_RP": 0.0, "ADRC_W0_RP": 25.0, "ADRC_K1_YAW": 5.0,
    "ADRC_K2_YAW": 4.82, "ADRC_W0_YAW": 20.0, "ADRC_K1_Z": 5.48, "ADRC_K2_Z": 2.43, "ADRC_W0_Z": 13.3,
    "ADRC_P_XY": 4.12, "ADRC_I_XY": 0.15, "ADRC_D_XY": 3.4,
    "LQR_Q_POS": 100.0, "LQR_Q_VEL": 10.0, "LQR_Q_ANG": 25.0, "LQR_Q_SWING": 10.0, "LQR_Q_INT": 10.0,
    "LQR_R_TORQUE": 25.0, "LQR_Q_Z": 100.0, "LQR_Q_VZ": 10.0, "LQR_Q_IZ": 10.0, "LQR_Q_YAW": 25.0,
    "LQR_Q_IYAW": 5.0,
}


def keys(kind: str) -> list[tuple[str, ...]]:
    """The tuned parameter groups of a controller (each group shares one value)."""
    name = table.TABLE[table.parse(kind)].name
    if name in KEYS:
        return KEYS[name]
    return [(k,) for k in table.TABLE[table.parse(kind)].cls.TUNED]


@dataclass(frozen=True)
class TuneScenario:
    name: str
    duration: float
    water: bool


SCENARIOS = (TuneScenario("transit", 10.0, False), TuneScenario("dipped", 10.0, True),
             TuneScenario("step", 8.0, False))


def _reference(name: str, t: float):
    if name == "step":
        return np.array([1.0, 0.0, 2.5]), np.zeros(3), np.zeros(3), 0.8
    if name == "transit":
        x, vx, ax = min_jerk(t, 0.0, 3.0, 0.0, 2.0)
        y, vy, ay = min_jerk(t, 0.0, 3.0, 0.0, -1.0)
        z, vz, az = min_jerk(t, 5.0, 7.0, 0.0, -0.3)
        return np.array([x, y, 2.0 + z]), np.array([vx, vy, vz]), np.array([ax, ay, az]), 0.0
    return np.zeros(3), np.zeros(3), np.zeros(3), (0.5 if t >= 2.0 else 0.0)


_PARAMS: dict = {}


def plant_params(plant: str = "flown", config: str | None = None):
    """The tuned plant's ``PlantParams`` (``slung_sitl.margins.plant_params``), built once."""
    key = (plant, config)
    if key not in _PARAMS:
        _PARAMS[key] = M.plant_params(plant, config)
    return _PARAMS[key]


def scenario_cost(kind: str, gains: dict, scn: TuneScenario, seed: int = 1, plant: str = "flown",
                  config: str | None = None) -> float:
    """The cost (module docstring) of one scenario flown by ``kind`` with ``gains`` (overrides) on
    ``plant`` (``config``: the configuration whose plant is "flown")."""
    p = plant_params(plant, config)
    if scn.water:
        pool = box_water(-500, 500, -500, 500, surface_z=-0.25, bottom_z=-20.0)
        env = Environment(wind=THESIS_WIND, current=THESIS_CURRENT, water=(pool,))
    else:
        env = Environment(wind=THESIS_WIND)
    plant = Plant(p, env, rng=np.random.default_rng(seed))
    cfg = SensorConfig.from_params({"SENS_LATENCY": LATENCY_TICKS})
    sens = Sensors(plant, cfg, rng=np.random.default_rng(seed + 1000))
    h = ControlLoop(plant, make_controller(kind, **gains), sens, physics_hz=round(1.0 / p.integration_dt))
    s0, v0 = plant.trim_hover((0.0, 0.0, 0.0 if scn.water else 2.0),
                              fill_volume=0.0 if scn.name == "step" else p.canister_volume)
    h.reset(s0, volts=v0)
    dt = h.dt
    n = int(round(scn.duration / dt))
    J = 0.0
    for k in range(n):
        pos_d, vel_d, acc_d, yaw_d = _reference(scn.name, h.t)
        h.tick(Setpoint(pos=pos_d, vel=vel_d, acc=acc_d, yaw=yaw_d))
        if k % EVERY:
            continue
        s = h.state
        err = np.abs(s.pos - pos_d)
        eul = s.euler
        e = float(np.sum(err)) / 0.1 + abs(math.remainder(eul[2] - yaw_d, 2 * math.pi)) / 0.1
        d = s.load_pos - s.pos
        sw2 = (d[0] ** 2 + d[1] ** 2) / max(d[2] ** 2, 1e-6)
        v = h.volts
        J += EVERY * dt * (e + 5.0 * sw2 + 1e-3 * float(np.sum((v - v.mean()) ** 2)))
        if (err.max() > 3.0 or not np.isfinite(e) or max(abs(eul[0]), abs(eul[1])) > 1.2 or s.landed
                or plant.events().ditched):
            return J + 1e3 + (n - k) * dt * 100.0
    return J


_PLANTS: dict = {}


def margin_penalty(kind: str, gains: dict, plant: str = "flown", config: str | None = None) -> tuple[float, dict]:
    """(penalty, {fill/loop: (pm, dm)}) of the margin constraint (module docstring) on ``plant``."""
    pen, seen = 0.0, {}
    for fill in ("empty", "full"):
        key = (plant, config, fill)
        if key not in _PLANTS:
            op = M.operating_point(fill, plant, plant_params(plant, config))
            _PLANTS[key] = (op, M.linear_plant(op))
        op, pm_ = _PLANTS[key]
        for sw in M.SWINGS:
            ll = M.build_loop(kind, op, 1, plant_model=pm_, swing=sw, **gains)
            if not ll.stable():
                return 1e4, {f"{fill}/swing {sw:g}": "unstable"}
            for loop in MARGIN_LOOPS:
                m = M.margins(ll.loop_gain(loop))
                pm, dm, gm = m["pm_deg"], m["dm_s"], m["gm_db"]
                if not np.isfinite(pm):
                    pm, dm = 90.0, 1.0          # no gain crossover: nothing to lose
                seen[f"{fill}/swing {sw:g}/{loop}"] = (round(pm, 1), round(dm * 1000, 1), round(gm, 1))
                pen += 20.0 * (max(0.0, PM_MIN - pm) + max(0.0, (DM_MIN - dm) * 1000.0) + max(0.0, GM_MIN - gm))
    return pen, seen


def total_cost(kind: str, gains: dict, plant: str = "flown", config: str | None = None) -> float:
    pen, _ = margin_penalty(kind, gains, plant, config)
    if pen >= 1e4:
        return 1e4 + pen
    return pen + sum(scenario_cost(kind, gains, s, plant=plant, config=config) for s in SCENARIOS)


def to_gains(kind: str, x) -> dict:
    out = {}
    for xi, group in zip(x, keys(kind)):
        for k in group:
            out[k] = max(0.0, math.exp(xi) - TD_FLOOR) if "_TD_" in k else math.exp(xi)
    return out


def to_vector(kind: str, g: dict) -> np.ndarray:
    x = []
    for group in keys(kind):
        k = group[0]
        x.append(math.log(g[k] + TD_FLOOR) if "_TD_" in k else math.log(max(g[k], 1e-4)))
    return np.array(x)


def rounded(g: dict) -> dict:
    """Gains rounded to 3 significant digits (as written into the parameter table)."""
    return {k: float(f"{v:.3g}") for k, v in g.items()}


def _eval(args):
    kind, g, plant, config = args
    try:
        return total_cost(kind, g, plant, config)
    except Exception:  # pragma: no cover - a numerical blow-up is a bad point, not a crash
        return 1e6


def tune(kind: str, starts: int = 3, maxfev: int = 40, seed: int = 11, workers: int = 1, log=print,
         start: dict | None = None, plant: str = "flown", config: str | None = None) -> dict:
    """Multi-start Nelder-Mead (module docstring); the best rounded gains, their cost, per start."""
    base = defaults()
    base.update(START)
    base.update(start or {})
    x0 = to_vector(kind, base)
    rng = np.random.default_rng(seed)
    xs = [x0] + [x0 + rng.normal(0.0, 0.5, len(x0)) for _ in range(starts - 1)]
    pool = ProcessPoolExecutor(workers) if workers > 1 else None
    runs = []
    for si, xs0 in enumerate(xs):
        cache: dict = {}

        def f(x):
            key = tuple(np.round(x, 6))
            if key not in cache:
                cache[key] = _eval((kind, rounded(to_gains(kind, x)), plant, config))
            return cache[key]
        simplex = [xs0] + [xs0 + 0.35 * np.eye(len(xs0))[i] for i in range(len(xs0))]
        if pool:
            for s, v in zip(simplex, pool.map(_eval, [(kind, rounded(to_gains(kind, s)), plant, config)
                                                    for s in simplex])):
                cache[tuple(np.round(s, 6))] = v
        c0 = f(xs0)
        res = minimize(f, xs0, method="Nelder-Mead",
                       options=dict(maxfev=maxfev, initial_simplex=np.array(simplex), xatol=0.02, fatol=1e-3))
        best = min(cache.items(), key=lambda kv: kv[1])
        runs.append({"start": si, "start_cost": c0, "cost": best[1], "evaluations": len(cache),
                     "gains": rounded(to_gains(kind, np.array(best[0])))})
        log(f"{kind} start {si}: cost {c0:.2f} -> {best[1]:.2f} ({len(cache)} evaluations, {res.message})")
    if pool:
        pool.shutdown()
    win = min(runs, key=lambda r: r["cost"])
    g = win["gains"]
    pen, seen = margin_penalty(kind, g, plant, config)
    return {"controller": table.TABLE[table.parse(kind)].name, "seed": seed, "plant": plant, "starts": runs,
            "cost": win["cost"], "gains": g, "margin_penalty": pen, "margins": seen,
            "scenario_costs": {s.name: scenario_cost(kind, g, s, plant=plant, config=config) for s in SCENARIOS}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", default="all", help=f"all or one of {', '.join(table.names())}")
    ap.add_argument("--starts", type=int, default=3)
    ap.add_argument("--maxfev", type=int, default=40, help="evaluations per start")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--plant", default="flown", choices=M.PLANTS,
                    help="flown (default: the configuration's plant, what the emulator flies) or seed")
    ap.add_argument("--config", default=None, metavar="FILE", help="the configuration whose plant is 'flown'")
    ap.add_argument("--out", default="tuning.json")
    a = ap.parse_args(argv)
    if a.maxfev < 1 or a.workers < 1 or a.starts < 1:
        ap.error("--maxfev, --starts and --workers must be >= 1")
    try:
        kinds = list(table.names()) if a.controller.lower() == "all" else [table.TABLE[table.parse(a.controller)].name]
        plant_params(a.plant, a.config)
    except (ValueError, OSError) as e:
        print(f"tuning: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    results = [tune(k, a.starts, a.maxfev, a.seed, a.workers, plant=a.plant, config=a.config) for k in kinds]
    atomic_write_text(a.out, json.dumps(results, indent=1))
    for r in results:
        print(r["controller"], f"cost {r['cost']:.3f}", json.dumps(r["gains"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
