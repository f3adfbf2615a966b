"""The robustness matrix: every controller of the table in cells that each change one thing from the
nominal flight, Monte Carlo over seeds *and* parameter draws, 95 % confidence intervals and a paired
test behind every "better".

The plant is the one the emulator flies (``slung_sitl.margins.flown_params``: the embedded default
configuration's, with its realistic terms) at a 1 ms step (the parameter draws below make the elastic
cord's axial mode too fast for the emulator's 2 ms; the 1 ms step changes nothing a user sees,
docs/physics.md); the chapter-4 scenarios fly the seed's. Nominal flight (10 s of sim time, 500 Hz
control): hover at 2 m with the empty canister
(0.1 kg) in the thesis wind, the emulator's sensors (noise, gyro bias) with 1 tick (2 ms) of latency,
a minimum-jerk 2 m transit in X over 0-3 s (velocity/acceleration feed-forward), then hold. Cells:
latency 0 / 10 / 20 ms, load +30 % (a heavier canister the estimate does not know of), cable x2
(the controllers keep the nominal length), b0 error +-30 % (the plant's inertia 1.3x / 0.7x the
nominal the controllers use: ADRC's b0, the LQR's model, the PID's tuning alike), wind x2, the full
canister (0.617 kg), and ``dipped``: hold over the sample point with the full canister dipped in the
0.7 m/s current (no transit) for 60 s, its horizontal error measured over the settled 30-60 s (the
first seconds after the start at the calm-air trim are the start-up transient of the current's drag). Per seed the parameter draws (the same for every controller: paired):
canister mass +-10 %, cable length +-10 %, inertia +-10 %, wind speed +-20 % (uniform), and the
sensor noise and plant seeds. Beyond the matrix (:data:`SHAPING`): the full-canister transit with
the anti-swing option (the velocity set-point moves with the canister's velocity relative to the quad,
gain 1/s, the vehicle's ``SWING_DAMP`` former default) against ZV and ZVD input shapers at the pendulum frequency (which make the
transit longer by half / one pendulum period, 0.55 / 1.1 s).

Metrics per run: stable (no divergence: tilt < 1.2 rad, position error < 2 m, not on the ground or
ditched), Z peak error (m), horizontal RMS error (m, over the cell's window: the whole run, or from
``Cell.settle`` on), max swing (rad) and the max swing
from 3 s after the transit's end (t >= 6 s unshaped). Per cell and controller: the stable fraction and the mean
with its 95 % CI (Student t) of each metric over the stable runs; per pair of controllers: the mean
paired difference, its 95 % CI and the Wilcoxon signed-rank p-value (two-sided) over the seeds both
flew stably. "A better than B" = p < 0.05 and the CI of the difference excludes 0.
"""
from __future__ import annotations

import math
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np
from scipy import stats

from autopilot.control import SensorConfig, Sensors, Setpoint, make_controller, table
from autopilot.layout import E
from autopilot.loop import ControlLoop
from autopilot.navigator import impulses
from physics import Environment, Plant, PlantParams, box_water
from physics.environment import THESIS_CURRENT, THESIS_WIND
from slung_sitl.experiments.scenarios import min_jerk
from slung_sitl.margins import flown_params

DURATION = 10.0
EVERY = 5
METRICS = ("z_peak", "h_rms", "swing_max", "swing_late")


@dataclass(frozen=True)
class Cell:
    name: str
    latency: int = 1            # ticks
    load: float = 1.0           # x canister shell mass
    cable: float = 1.0          # x cable length
    inertia: float = 1.0        # x Ixx, Iyy, Izz
    wind: float = 1.0           # x wind speed
    full: bool = False
    dipped: bool = False
    shaping: str = ""           # "", "antiswing", "zv", "zvd": the transit's anti-swing option
    duration: float = DURATION  # s of sim time
    settle: float = 0.0         # s: the horizontal RMS is measured from here (the settled window)


CELLS = (Cell("nominal"), Cell("latency 0 ms", latency=0), Cell("latency 10 ms", latency=5),
         Cell("latency 20 ms", latency=10), Cell("load +30 %", load=1.3), Cell("cable x2", cable=2.0),
         Cell("b0 +30 %", inertia=1 / 1.3), Cell("b0 -30 %", inertia=1 / 0.7), Cell("wind x2", wind=2.0),
         Cell("full canister", full=True), Cell("dipped", full=True, dipped=True, duration=60.0, settle=30.0))
#: the anti-swing option against input shaping, on the full-canister transit
SHAPING = (Cell("full, anti-swing", full=True, shaping="antiswing"), Cell("full, ZV shaper", full=True, shaping="zv"),
           Cell("full, ZVD shaper", full=True, shaping="zvd"))
ANTISWING = 1.0             # 1/s, the vehicle's SWING_DAMP as it was by default (now 0: see docs/control.md)


def draws(seed: int) -> dict:
    """The parameter draws of one seed (the same for every controller)."""
    r = np.random.default_rng(10_000 + seed)
    return {"load": r.uniform(0.9, 1.1), "cable": r.uniform(0.9, 1.1), "inertia": r.uniform(0.9, 1.1),
            "wind": r.uniform(0.8, 1.2)}


def shaper(kind: str, params: PlantParams) -> tuple[tuple[float, float], ...]:
    """((time s, amplitude), ...) of the ZV / ZVD input shaper (the vehicle's impulses,
    :func:`autopilot.navigator.impulses`) at the pendulum's frequency w = sqrt(g / (L + r_pen))
    (undamped: the cable in air; the vehicle adds the load's share, 1 + m/M), or the identity."""
    w = math.sqrt(params.vehicle_gravity / (params.cable_length + params.cable_r_pen))
    n = {"zv": 2, "zvd": 3}.get(kind, 1)
    period, *amps = impulses({"zv": 1, "zvd": 2}.get(kind, 0), w, 0.0)
    return tuple((0.5 * period * i, amps[i]) for i in range(n))


def reference(cell: Cell, t: float, shape=((0.0, 1.0),)):
    """(pos, vel, acc) of the cell's set-point at ``t``: hold, or the 2 m transit convolved with the
    shaper's impulses (the nominal controllers' design length: the shaper knows the nominal cable)."""
    if cell.dipped:
        return np.zeros(3), np.zeros(3), np.zeros(3)
    x = vx = ax = 0.0
    for ti, ai in shape:
        a, b, c = min_jerk(t - ti, 0.0, 3.0, 0.0, 2.0)
        x, vx, ax = x + ai * a, vx + ai * b, ax + ai * c
    return np.array([x, 0.0, 2.0]), np.array([vx, 0.0, 0.0]), np.array([ax, 0.0, 0.0])


def fly(cell: Cell, kind: str, seed: int) -> dict:
    """One run: its metrics (module docstring) and why it stopped, if it did."""
    d = draws(seed)
    # the flown plant's terms at a 1 ms step: a drawn lighter canister or shorter cord makes the elastic
    # cord's axial mode faster than the emulator's 2 ms step integrates (PlantParams refuses it)
    p0 = replace(flown_params(), integration_dt=1e-3)
    f = cell.inertia * d["inertia"]
    p = replace(p0, canister_mass=p0.canister_mass * cell.load * d["load"],
                cable_length=p0.cable_length * cell.cable * d["cable"],
                vehicle_ixx=p0.vehicle_ixx * f, vehicle_iyy=p0.vehicle_iyy * f, vehicle_izz=p0.vehicle_izz * f)
    wind = replace(THESIS_WIND, speed=THESIS_WIND.speed * cell.wind * d["wind"])
    if cell.dipped:
        pool = box_water(-500, 500, -500, 500, surface_z=-0.25, bottom_z=-20.0)
        env = Environment(wind=wind, current=THESIS_CURRENT, water=(pool,))
    else:
        env = Environment(wind=wind)
    plant = Plant(p, env, rng=np.random.default_rng(seed))
    sens = Sensors(plant, SensorConfig.from_params({"SENS_LATENCY": cell.latency}), rng=np.random.default_rng(seed + 1000))
    h = ControlLoop(plant, make_controller(kind), sens, physics_hz=round(1.0 / p.integration_dt))
    s0, v0 = plant.trim_hover((0.0, 0.0, 0.0 if cell.dipped else 2.0),
                              fill_volume=p.canister_volume if cell.full else 0.0)
    h.reset(s0, volts=v0)
    n = int(round(cell.duration / h.dt))
    shape = shaper(cell.shaping, p0)
    t_late = 3.0 + shape[-1][0] + 3.0          # 3 s after the (shaped) transit's end
    zp, h2, k2, sw, swl, reason = 0.0, 0.0, 0, 0.0, 0.0, ""
    h0, k0 = 0.0, 0                              # the start-up window (before ``settle``, at most 10 s)
    for k in range(n):
        pos_d, vel_d, acc_d = reference(cell, h.t, shape)
        vel_sp = vel_d
        if cell.shaping == "antiswing":     # as the vehicle's SWING_DAMP, from the estimate's load rate
            lv = h.estimate.vector()[E.LVREL:E.LVREL + 3]
            vel_sp = vel_d + ANTISWING * np.array([lv[0], lv[1], 0.0])
        h.tick(Setpoint(pos=pos_d, vel=vel_sp, acc=acc_d, yaw=0.0))
        if k % EVERY:
            continue
        s = h.state
        e = s.pos - pos_d
        eul = s.euler
        ditched = plant.events().ditched
        if (not np.all(np.isfinite(e)) or max(abs(eul[0]), abs(eul[1])) > 1.2 or np.abs(e).max() > 2.0 or s.landed
                or ditched):
            reason = "ditched" if ditched else ("on the ground" if s.landed else "diverged")
            break
        zp = max(zp, abs(e[2]))
        if h.t >= cell.settle:
            h2 += e[0] ** 2 + e[1] ** 2
            k2 += 1
        elif h.t < DURATION:
            h0 += e[0] ** 2 + e[1] ** 2
            k0 += 1
        dd = s.load_pos - s.pos
        a = math.atan2(math.hypot(dd[0], dd[1]), -dd[2])
        sw = max(sw, a)
        if h.t >= t_late:
            swl = max(swl, a)
    out = {"cell": cell.name, "ctrl": table.TABLE[table.parse(kind)].name, "seed": seed, "stable": not reason,
           "reason": reason, "z_peak": zp, "h_rms": math.sqrt(h2 / max(k2, 1)) if k2 else math.nan,
           "swing_max": sw, "swing_late": swl, "window": window(cell),
           "h_rms_start": math.sqrt(h0 / k0) if k0 else math.nan}
    return out


def window(cell: Cell) -> str:
    """The horizontal RMS's window of ``cell``, in words ("" for the whole run)."""
    return f"{cell.settle:g}-{cell.duration:g} s" if cell.settle > 0 else ""


def _fly(args):
    return fly(*args)


def run_matrix(seeds: int = 6, workers: int = 1, kinds=None, cells=CELLS, progress=None) -> list[dict]:
    """Every (cell, controller, seed 1..``seeds``); in ``workers`` spawned processes."""
    kinds = list(kinds or table.names())
    specs = [(c, k, s) for c in cells for k in kinds for s in range(1, seeds + 1)]
    if workers <= 1:
        res = []
        for i, sp in enumerate(specs):
            res.append(_fly(sp))
            if progress:
                progress(res[-1], i + 1, len(specs))
        return res
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as ex:
        res = []
        for i, r in enumerate(ex.map(_fly, specs, chunksize=2)):
            res.append(r)
            if progress:
                progress(r, i + 1, len(specs))
        return res


def mean_ci(v) -> tuple[float, float, float]:
    """(mean, low, high) of the 95 % Student-t confidence interval (nan when empty; the mean alone
    for one value)."""
    v = np.asarray([x for x in v if np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, math.nan
    m = float(v.mean())
    if len(v) == 1:
        return m, math.nan, math.nan
    h = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return m, m - h, m + h


def paired(a: dict, b: dict, key: str) -> dict:
    """Paired comparison of ``key`` between two controllers' runs (seed -> run) over the seeds both
    flew stably: mean difference a - b with its 95 % CI, Wilcoxon p, and which is better (lower)."""
    common = sorted(s for s in a if s in b and a[s]["stable"] and b[s]["stable"])
    d = np.array([a[s][key] - b[s][key] for s in common])
    m, lo, hi = mean_ci(d)
    if len(d) >= 2 and np.any(d != 0):
        p = float(stats.wilcoxon(d).pvalue)
    else:
        p = math.nan
    better = ""
    if np.isfinite(p) and p < 0.05 and np.isfinite(lo) and (hi < 0 or lo > 0):
        better = "a" if hi < 0 else "b"
    return {"n": len(d), "diff": m, "lo": lo, "hi": hi, "p": p, "better": better}


def summarise(results: list[dict]) -> dict:
    """{"cells": {(cell, ctrl): {...}}, "pairs": {(cell, a, b, key): paired(...)}}."""
    by: dict = {}
    for r in results:
        by.setdefault((r["cell"], r["ctrl"]), {})[r["seed"]] = r
    cells = {}
    for (c, k), runs in by.items():
        ok = [r for r in runs.values() if r["stable"]]
        cells[(c, k)] = {"stable": len(ok), "n": len(runs),
                         **{m: mean_ci([r[m] for r in ok]) for m in METRICS}}
    pairs = {}
    ctrls = sorted({k for _, k in by}, key=lambda n: table.parse(n))
    for c in dict.fromkeys(cc for cc, _ in by):
        for a, b in combinations(ctrls, 2):
            if (c, a) in by and (c, b) in by:
                for m in METRICS:
                    pairs[(c, a, b, m)] = paired(by[(c, a)], by[(c, b)], m)
    return {"cells": cells, "pairs": pairs}


def _ci(t, scale=1.0, nd=1):
    m, lo, hi = t
    if not np.isfinite(m):
        return "—"
    if not np.isfinite(lo):
        return f"{m * scale:.{nd}f}"
    return f"{m * scale:.{nd}f} [{lo * scale:.{nd}f}, {hi * scale:.{nd}f}]"


def matrix_md(results: list[dict]) -> str:
    """The matrix (per cell and controller) and the paired comparisons, Markdown."""
    s = summarise(results)
    windows = {r["cell"]: r.get("window", "") for r in results}
    L = ["| cell | controller | stable | Z peak (cm) | horizontal RMS (cm) | max swing (deg) | swing 3 s after the transit (deg) |",
         "|---|---|---|---|---|---|---|"]
    for (c, k), v in s["cells"].items():
        win = f" ({windows[c]})" if windows.get(c) else ""
        L.append(f"| {c} | {k} | {v['stable']}/{v['n']} | {_ci(v['z_peak'], 100)} | {_ci(v['h_rms'], 100)}{win} | "
                 f"{_ci(v['swing_max'], 180 / math.pi, 0)} | {_ci(v['swing_late'], 180 / math.pi, 1)} |")
    L += ["", "Paired differences (a - b, mean [95 % CI], Wilcoxon p; **bold**: a significant difference):", "",
          "| cell | a vs b | Z peak (cm) | horizontal RMS (cm) | swing 3 s after the transit (deg) |", "|---|---|---|---|---|"]
    seen = dict.fromkeys((c, a, b) for (c, a, b, _m) in s["pairs"])
    for c, a, b in seen:
        cols = []
        for m, sc in (("z_peak", 100), ("h_rms", 100), ("swing_late", 180 / math.pi)):
            q = s["pairs"][(c, a, b, m)]
            txt = (f"{q['diff'] * sc:+.2f} [{q['lo'] * sc:+.2f}, {q['hi'] * sc:+.2f}], p {q['p']:.3f}"
                   if np.isfinite(q["lo"]) and np.isfinite(q["p"]) else "—")
            if q["better"]:
                txt = f"**{txt} ({a if q['better'] == 'a' else b} lower)**"
            cols.append(txt)
        L.append(f"| {c} | {a} vs {b} | " + " | ".join(cols) + " |")
    return "\n".join(L) + "\n"


def matrix_csv(results: list[dict]) -> str:
    """One line per run."""
    keys = ("cell", "ctrl", "seed", "stable", "reason") + METRICS
    L = [",".join(keys)]
    for r in results:
        L.append(",".join(str(r[k]) if not isinstance(r[k], float) else f"{r[k]:.6g}" for k in keys))
    return "\n".join(L) + "\n"
