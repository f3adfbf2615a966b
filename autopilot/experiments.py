"""``slung-sitl experiments``: the thesis' chapter 4 (PID vs PD-ADRC) with numbers, and beyond.

    slung-sitl experiments --out build/experiments --workers 2 [--only 4.2] [--seeds 5]
                           [--docs docs/experiments] [--duration S]

Both controllers fly the same plant (``PlantParams.from_seed()``, ERRATA physics), the same
disturbances, ideal sensors (the thesis is noise-free except 4.3's injected angular-acceleration
noise). Scenarios (see docs/experiments.md for the reasoning behind each choice):

* ``4.1-phi0.04``, ``4.1-phi0.4``: attitude set-point (X/Y loops off, ``Setpoint.attitude``), Z held;
  thesis wind from t = 0; the canister is dipped at t = 10 s by a 0.15 m minimum-jerk descent whose
  timing puts the hanging canister's bottom on the pool surface (z_w = -0.40 m) at exactly 10 s.
* ``4.2-x0.1/0.3/0.4``: spatial step (X, 0, 0) at t = 0 after a 5 s settle, canister submerged in a
  pool (z_w = -0.25 m) from the start, wind and current from t = 12 s (``FluidLaw.t_on``).
* ``4.3-ts0.1``, ``4.3-ts0.005``: trajectory (X 0->1 m, Y 0->0.5 m over 2..8 s, then a descent to
  Z = -0.5 m over 10..16 s that dips the canister into a pool at z_w = -0.75 m), thesis wind and
  current, band-limited white noise of power 0.005 at sample time 0.1 s / 0.005 s on the three Euler
  angle accelerations (sigma = sqrt(P/Ts), ERRATA 21), seeded.
* ``hold-full``, ``hold-empty``: 60 s position hold over the sample point, canister in the current.
* ``4.1w-phi0.04``, ``4.1w-phi0.4``: the second reading of 4.1: canister in the water from t = 0
  (as 4.2), current switched on at t = 10 s (``FluidLaw.t_on``), Z held at 0 exactly.
* ``4.3-clean``: 4.3 without noise, the reference for the noise-induced error.
* ``sweep-x-<s>``: 4.2 conditions with X steps 0.1..8 m; ``sweep-phi-<s>``: 4.1w conditions with
  phi set-points 0.04..1.1 rad (tilt limit raised to 1.3 rad).

The canister is **full** (523.6 ml, 0.617 kg) in the thesis scenarios: submerged, its apparent weight
(6.05 N - 5.06 N buoyancy = 0.99 N) equals the thesis' 0.1 kg canister's weight in air, so the cable
stays taut as in the thesis' rigid-rod model; an empty canister floats (ERRATA §4) and the cable
would go slack. Sim time only (no wall clock inside a run) and seeded generators; the wall clock is
read only for progress and timing output.
"""
from __future__ import annotations

import csv
import io
import math
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

RECORD_EVERY = 5            # control ticks per recorded sample (500 Hz control -> 100 Hz record)
WARMUP = 5.0                # s of settling before t = 0 where a scenario starts from a non-trim state
TILT_BOUND = 1.2            # rad: beyond it a run counts as unstable
STOP_TILT = 1.5             # rad: the run is stopped early
STOP_POS = 20.0             # m: horizontal error at which a position run is stopped early
Z_BOUND = 1.0               # m: altitude error bound for stability
CONTROLLERS = ("PID", "ADRC")
LABEL = {"PID": "PID", "ADRC": "PD-ADRC"}
COLOR = {"PID": "tab:red", "ADRC": "tab:blue"}


# ---- scenarios ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    name: str
    group: str                  # 4.1, 4.2, 4.3, hold, sweep-x, sweep-phi
    kind: str                   # attitude | step | trajectory | hold
    duration: float             # s of recorded sim time (t >= 0)
    size: float = 0.0           # phi (rad) or X step (m)
    noise_ts: float = 0.0       # noise sample time (0: no noise)
    surface: float = -0.25      # pool surface z_w (m); the quad starts at Z = 0
    fill: str = "full"          # full | empty
    t_dist: float = 0.0         # disturbance onset (s) for the "after" metrics
    warmup: float = 0.0         # s of settling at t < 0
    max_tilt: float | None = None
    noisy: bool = False         # Monte Carlo over seeds applies


def _scenarios() -> dict[str, Scenario]:
    S: list[Scenario] = []
    for phi in (0.04, 0.4):
        S.append(Scenario(f"4.1-phi{phi:g}", "4.1", "attitude", 25.0, size=phi, surface=-0.40, t_dist=10.0))
    for phi in (0.04, 0.4):
        S.append(Scenario(f"4.1w-phi{phi:g}", "4.1w", "attitude", 25.0, size=phi, surface=-0.25, t_dist=10.0,
                          warmup=WARMUP))
    for x in (0.1, 0.3, 0.4):
        S.append(Scenario(f"4.2-x{x:g}", "4.2", "step", 30.0, size=x, surface=-0.25, t_dist=12.0,
                          warmup=WARMUP))
    for ts in (0.1, 0.005):
        S.append(Scenario(f"4.3-ts{ts:g}", "4.3", "trajectory", 30.0, noise_ts=ts, surface=-0.75,
                          t_dist=10.0, noisy=True))
    S.append(Scenario("4.3-clean", "4.3", "trajectory", 30.0, surface=-0.75, t_dist=10.0))
    S.append(Scenario("hold-full", "hold", "hold", 60.0, surface=-0.25, fill="full", warmup=WARMUP))
    S.append(Scenario("hold-empty", "hold", "hold", 60.0, surface=-0.25, fill="empty", warmup=WARMUP))
    for x in SWEEP_X:
        S.append(Scenario(f"sweep-x-{x:g}", "sweep-x", "step", 25.0, size=x, surface=-0.25, t_dist=12.0,
                          warmup=WARMUP))
    for phi in SWEEP_PHI:
        S.append(Scenario(f"sweep-phi-{phi:g}", "sweep-phi", "attitude", 20.0, size=phi, surface=-0.25,
                          t_dist=10.0, max_tilt=1.3, warmup=WARMUP))
    return {s.name: s for s in S}


SWEEP_X = (0.1, 0.25, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)
SWEEP_PHI = (0.04, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1)
SCENARIOS = _scenarios()
GROUPS = ("4.1", "4.1w", "4.2", "4.3", "hold", "sweep-x", "sweep-phi")


def select(only: list[str] | None) -> list[Scenario]:
    """Scenario names, group names (4.1, 4.2, 4.3, hold, sweep-x, sweep-phi), ``thesis``, ``sweep``
    or ``all``; a trailing ``*`` matches a prefix."""
    if not only:
        return list(SCENARIOS.values())
    out: list[Scenario] = []
    for item in only:
        for tok in str(item).split(","):
            tok = tok.strip()
            if not tok:
                continue
            if tok == "all":
                hit = list(SCENARIOS.values())
            elif tok == "thesis":
                hit = [s for s in SCENARIOS.values() if s.group in ("4.1", "4.1w", "4.2", "4.3")]
            elif tok == "sweep":
                hit = [s for s in SCENARIOS.values() if s.group.startswith("sweep")]
            elif tok.endswith("*"):
                hit = [s for s in SCENARIOS.values() if s.name.startswith(tok[:-1])]
            else:
                hit = [s for s in SCENARIOS.values() if s.name == tok or s.group == tok]
            if not hit:
                raise KeyError(f"unknown scenario {tok!r} (groups: {', '.join(GROUPS)}, thesis, sweep, all; "
                               f"names: {', '.join(SCENARIOS)})")
            out += [s for s in hit if s not in out]
    return out


# ---- trajectories ---------------------------------------------------------------------------------
def min_jerk(t: float, t0: float, t1: float, a: float, b: float) -> tuple[float, float, float]:
    """Minimum-jerk move a -> b over [t0, t1]: (position, velocity, acceleration)."""
    if t <= t0:
        return a, 0.0, 0.0
    if t >= t1:
        return b, 0.0, 0.0
    T = t1 - t0
    s = (t - t0) / T
    d = b - a
    return (a + d * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5),
            d * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T,
            d * (60 * s - 180 * s ** 2 + 120 * s ** 3) / T ** 2)


DIP_DEPTH = 0.15      # m of descent in 4.1 (and the sweeps in 4.1 conditions)
DIP_TIME = 2.0        # s, its duration


def dip_start() -> float:
    """Start of 4.1's descent so that the hanging canister's bottom (0.35 m below the CM at Z = 0)
    reaches the surface (0.40 m below) -- one third of the 0.15 m descent -- at exactly t = 10 s."""
    from scipy.optimize import brentq

    s = brentq(lambda s: 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5 - (0.05 / DIP_DEPTH), 0.0, 1.0)
    return 10.0 - s * DIP_TIME


TRAJ_XY = (2.0, 8.0, 1.0, 0.5)    # t0, t1, X, Y of 4.3's horizontal move
TRAJ_Z = (10.0, 16.0, -0.5)       # t0, t1, Z of 4.3's descent


def reference(scn: Scenario, t: float):
    """(pos, vel, acc, attitude) set-point of a scenario at sim time t."""
    z = np.zeros(3)
    if scn.kind == "attitude" and scn.group in ("4.1w", "sweep-phi"):
        return np.zeros(3), z, z, ((scn.size if t >= 0.0 else 0.0), 0.0)
    if scn.kind == "attitude":
        t0 = dip_start()
        zd, vz, az = min_jerk(t, t0, t0 + DIP_TIME, 0.0, -DIP_DEPTH)
        return np.array([0.0, 0.0, zd]), np.array([0.0, 0.0, vz]), np.array([0.0, 0.0, az]), (scn.size, 0.0)
    if scn.kind == "step":
        return np.array([scn.size if t >= 0.0 else 0.0, 0.0, 0.0]), z, z, None
    if scn.kind == "hold":
        return z.copy(), z, z, None
    # trajectory
    t0, t1, X, Y = TRAJ_XY
    x, vx, ax = min_jerk(t, t0, t1, 0.0, X)
    y, vy, ay = min_jerk(t, t0, t1, 0.0, Y)
    zt0, zt1, Z = TRAJ_Z
    zz, vz, az = min_jerk(t, zt0, zt1, 0.0, Z)
    return np.array([x, y, zz]), np.array([vx, vy, vz]), np.array([ax, ay, az]), None


# ---- one run --------------------------------------------------------------------------------------
def build(scn: Scenario, ctrl: str, seed: int = 1):
    """Plant, harness and set-point function of one run (no wall clock, seeded generators)."""
    from autopilot.control import SensorConfig, Sensors, Setpoint, make_controller
    from autopilot.loop import ControlLoop
    from physics import Environment, Noise, Plant, PlantParams, box_water
    from physics.environment import THESIS_CURRENT, THESIS_WIND

    params = PlantParams.from_seed()
    wind, current = THESIS_WIND, THESIS_CURRENT
    if scn.group in ("4.2", "sweep-x"):
        wind, current = replace(wind, t_on=scn.t_dist), replace(current, t_on=scn.t_dist)
    elif scn.group in ("4.1w", "sweep-phi"):
        current = replace(current, t_on=scn.t_dist)
    noise = Noise(0.005, scn.noise_ts) if scn.noise_ts > 0 else Noise()
    pool = box_water(-5000.0, 5000.0, -5000.0, 5000.0, surface_z=scn.surface, bottom_z=scn.surface - 20.0)
    env = Environment(wind=wind, current=current, water=(pool,), noise=noise)
    plant = Plant(params, env, rng=np.random.default_rng(seed))
    sensors = Sensors(plant, SensorConfig.ideal(), rng=np.random.default_rng(seed + 1000))
    fill = params.canister_volume if scn.fill == "full" else 0.0
    s0, v0 = plant.trim_hover((0.0, 0.0, 0.0), yaw=0.0, fill_volume=fill)
    if scn.warmup > 0:
        s0 = s0.replace(t=-scn.warmup)
    h = ControlLoop(plant, make_controller(ctrl), sensors, physics_hz=round(1.0 / plant.dt), control_hz=500.0)
    h.reset(s0, volts=v0)       # bumpless start from the trim voltages (as tests/autopilot/flight_util)

    cache: dict[float, Setpoint] = {}

    def setpoint(t: float) -> Setpoint:
        sp = cache.get(t)
        if sp is None:
            pos, vel, acc, att = reference(scn, t)
            sp = Setpoint(pos=pos, vel=vel, acc=acc, yaw=0.0, attitude=att, max_tilt=scn.max_tilt)
            cache.clear()
            cache[t] = sp
        return sp
    return h, setpoint, params


def _watch(scn: Scenario):
    """A ``stop`` callback that flags ditching (the quad's legs on the water), divergence, NaN."""
    flags = {"ditched": False, "diverged": False, "reason": ""}
    pos_mode = scn.kind != "attitude"

    def stop(h) -> bool:
        s = h.state
        if s.landed:
            flags["ditched"] = True
            flags["reason"] = f"quad on the water at t = {s.t:.2f} s"
            return True
        e = s.euler
        if not (abs(e[0]) < STOP_TILT and abs(e[1]) < STOP_TILT) or not np.all(np.isfinite(e)):
            flags["diverged"] = True
            flags["reason"] = f"tilt beyond {STOP_TILT} rad at t = {s.t:.2f} s"
            return True
        if pos_mode:
            p = s.pos
            if abs(p[0]) > STOP_POS + 5 or abs(p[1]) > STOP_POS or abs(p[2]) > STOP_POS:
                flags["diverged"] = True
                flags["reason"] = f"position beyond {STOP_POS} m at t = {s.t:.2f} s"
                return True
        return False
    return stop, flags


def simulate(scn: Scenario, ctrl: str, seed: int = 1, duration: float | None = None) -> dict:
    """Fly one scenario with one controller; returns the recorded arrays (t >= 0) and run flags."""
    h, sp, params = build(scn, ctrl, seed)
    stop, flags = _watch(scn)
    if scn.warmup > 0:
        h.run(sp, scn.warmup, record=False, stop=stop)
    dur = scn.duration if duration is None else min(duration, scn.duration)
    rec = h.run(sp, dur, record=RECORD_EVERY, stop=stop) if not (flags["ditched"] or flags["diverged"]) else None
    if rec is None or len(rec["t"]) == 0:
        rec = h.run(sp, 0.0, record=1)
    # references on the recorded grid
    t = rec["t"]
    ref_pos = np.array([reference(scn, ti)[0] for ti in t])
    if scn.kind == "attitude":
        ref_att = np.tile([scn.size, 0.0, 0.0], (len(t), 1))
    else:
        ref_att = np.full((len(t), 3), np.nan)
    rec["ref_pos"], rec["ref_att"] = ref_pos, ref_att
    rec["fill_ml"] = np.array([h.state.fill_volume * 1e6])
    rec.update({"_ditched": flags["ditched"], "_diverged": flags["diverged"], "_reason": flags["reason"],
                "_t_end": float(h.t), "_duration": dur, "_surface": scn.surface,
                "_r_load": params.canister_radius})
    return rec


# ---- metrics --------------------------------------------------------------------------------------
def _trapz(y, t):
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def step_metrics(t, y, y0, y1, t0=0.0, t_end=None, band=0.05):
    """Rise time 10->90 % (s after t0), overshoot (fraction of the step), settling time into
    +-band of the step (s after t0; NaN if still outside at ``t_end``), over the window [t0, t_end)."""
    m = (t >= t0) & (t < (t_end if t_end is not None else np.inf))
    tt, yy = t[m], y[m]
    s = y1 - y0
    if len(tt) < 3 or s == 0:
        return math.nan, math.nan, math.nan
    r = (yy - y0) / s
    i10 = np.nonzero(r >= 0.1)[0]
    i90 = np.nonzero(r >= 0.9)[0]
    rise = float(tt[i90[0]] - tt[i10[0]]) if len(i10) and len(i90) else math.nan
    over = max(0.0, float(r.max()) - 1.0)
    out = np.nonzero(np.abs(r - 1.0) > band)[0]
    if not len(out):
        settle = 0.0
    elif out[-1] + 1 < len(tt):
        settle = float(tt[out[-1] + 1] - t0)
    else:
        settle = math.nan
    return rise, over, settle


def _hf_rms(t, e, window=1.0):
    """RMS of e minus its centred moving average over ``window`` s: the 'small oscillations'."""
    if len(t) < 5:
        return math.nan
    dt = float(np.median(np.diff(t)))
    k = max(3, int(round(window / dt)) | 1)
    if len(e) <= k:
        return math.nan
    ker = np.ones(k) / k
    smooth = np.convolve(e, ker, mode="same")
    core = slice(k // 2, len(e) - k // 2)
    d = (e - smooth)[core]
    return float(np.sqrt(np.mean(d ** 2)))


AXES = {"attitude": ("phi", "theta", "psi", "Z"), "step": ("X", "Y", "Z"),
        "trajectory": ("X", "Y", "Z"), "hold": ("X", "Y", "Z")}


def axis_signal(rec, axis):
    """(actual, reference) arrays of an axis."""
    if axis in ("X", "Y", "Z"):
        i = "XYZ".index(axis)
        return rec["pos"][:, i], rec["ref_pos"][:, i]
    i = ("phi", "theta", "psi").index(axis)
    return rec["euler"][:, i], rec["ref_att"][:, i]


def metrics(scn: Scenario, rec) -> dict:
    """Per-axis and per-run metrics of one recorded run."""
    t = rec["t"]
    finite = bool(np.all(np.isfinite(rec["pos"])) and np.all(np.isfinite(rec["euler"])))
    out: dict = {"axes": {}}
    for ax in AXES[scn.kind]:
        y, r = axis_signal(rec, ax)
        e = r - y
        if ax == "psi":
            e = (e + math.pi) % (2 * math.pi) - math.pi
        a = np.abs(e)
        pre = t < scn.t_dist if scn.t_dist > 0 else np.zeros_like(t, bool)
        post = ~pre
        m = {"iae": _trapz(a, t), "rms": float(np.sqrt(np.mean(e ** 2))) if len(e) else math.nan,
             "max": float(a.max()) if len(a) else math.nan,
             "iae_pre": _trapz(a[pre], t[pre]) if scn.t_dist > 0 else math.nan,
             "max_pre": float(a[pre].max()) if scn.t_dist > 0 and pre.any() else math.nan,
             "iae_post": _trapz(a[post], t[post]) if scn.t_dist > 0 else math.nan,
             "max_post": float(a[post].max()) if scn.t_dist > 0 and post.any() else math.nan,
             "hf_rms": _hf_rms(t, e), "noise_rms": math.nan, "rise": math.nan, "overshoot": math.nan, "settle": math.nan}
        step = _step_spec(scn, ax)
        if step is not None:
            y0, y1, t0, t1 = step
            m["rise"], m["overshoot"], m["settle"] = step_metrics(t, y, y0, y1, t0, t1)
        out["axes"][ax] = m
    # whole-run quantities
    tilt = np.max(np.abs(rec["euler"][:, :2])) if len(t) else math.nan
    hz = np.hypot(rec["pos"][:, 0] - rec["ref_pos"][:, 0], rec["pos"][:, 1] - rec["ref_pos"][:, 1])
    ez = np.abs(rec["pos"][:, 2] - rec["ref_pos"][:, 2])
    depth = scn.surface - (rec["load_pos"][:, 2] - rec["_r_load"])      # canister bottom below the surface
    wet = np.nonzero(depth > 0)[0]
    out.update({
        "max_swing": float(np.max(rec["cable_angle"])) if len(t) else math.nan,
        "max_tension": float(np.max(rec["tension"])) if len(t) else math.nan,
        "max_tilt": float(tilt),
        "max_h_err": float(hz.max()) if scn.kind != "attitude" and len(t) else math.nan,
        "rms_h_err": float(np.sqrt(np.mean(hz ** 2))) if scn.kind != "attitude" and len(t) else math.nan,
        "max_z_err": float(ez.max()) if len(t) else math.nan,
        "t_wet": float(t[wet[0]]) if len(wet) else math.nan,
        "fill_ml": float(rec["fill_ml"][0]),
        "ditched": bool(rec["_ditched"]), "diverged": bool(rec["_diverged"]), "reason": rec["_reason"],
        "t_end": rec["_t_end"],
    })
    hbound = max(2.0, 2.0 * scn.size) if scn.kind != "attitude" else math.inf
    stable = (finite and not rec["_ditched"] and not rec["_diverged"] and tilt < TILT_BOUND
              and out["max_z_err"] < Z_BOUND and (scn.kind == "attitude" or out["max_h_err"] < hbound))
    out["stable"] = bool(stable)
    if not stable and not out["reason"]:
        out["reason"] = ("non-finite state" if not finite else f"tilt {tilt:.2f} rad" if tilt >= TILT_BOUND
                         else f"Z error {out['max_z_err']:.2f} m" if out["max_z_err"] >= Z_BOUND
                         else f"horizontal error {out['max_h_err']:.2f} m")
    # settled at the end: the last 3 s inside 5 % of the target (commanded axis) / 2 cm (others)
    last = t >= (t[-1] - 3.0) if len(t) else t
    ok = True
    for ax in AXES[scn.kind]:
        y, r = axis_signal(rec, ax)
        if scn.kind == "attitude" and ax != "phi":
            continue
        tol = 0.05 * abs(scn.size) if (_step_spec(scn, ax) is not None and scn.size) else 0.02
        ok = ok and bool(np.all(np.abs((r - y)[last]) <= max(tol, 0.005)))
    out["settled"] = bool(ok and stable and rec["_t_end"] >= rec["_duration"] - 1e-6)
    return out


def _step_spec(scn: Scenario, ax: str):
    """(y0, y1, t0, t_end) of an axis' step, or None."""
    if scn.kind == "attitude" and ax == "phi":
        return 0.0, scn.size, 0.0, scn.t_dist
    if scn.kind == "step" and ax == "X":
        return 0.0, scn.size, 0.0, scn.t_dist
    if scn.kind == "trajectory":
        if ax == "X":
            return 0.0, TRAJ_XY[2], TRAJ_XY[0], TRAJ_Z[0]
        if ax == "Y":
            return 0.0, TRAJ_XY[3], TRAJ_XY[0], TRAJ_Z[0]
        if ax == "Z":
            return 0.0, TRAJ_Z[2], TRAJ_Z[0], None
    return None


# ---- files ----------------------------------------------------------------------------------------
CSV_COLS = (["t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
             "x_ref", "y_ref", "z_ref", "phi_ref", "theta_ref", "psi_ref",
             "phi_d", "theta_d", "psi_d", "U1", "U2", "U3", "U4", "V1", "V2", "V3", "V4",
             "load_x", "load_y", "load_z", "cable_angle", "tension", "vbus", "taut"])


def run_csv(rec) -> str:
    cols = [rec["t"][:, None], rec["pos"], rec["vel"], rec["euler"], rec["omega"], rec["ref_pos"],
            rec["ref_att"], rec["attitude_d"], rec["U"], rec["volts"], rec["load_pos"],
            rec["cable_angle"][:, None], rec["tension"][:, None], rec["vbus"][:, None], rec["taut"][:, None]]
    data = np.hstack([np.asarray(c, float).reshape(len(rec["t"]), -1) for c in cols])
    buf = io.StringIO()
    buf.write(",".join(CSV_COLS) + "\n")
    np.savetxt(buf, data, fmt="%.6g", delimiter=",")
    return buf.getvalue()


def _write(path: Path, text: str) -> None:
    from mission.fileio import atomic_write_text

    atomic_write_text(Path(path), text)


def save_fig(fig, path: Path, dpi: int = 80) -> None:
    """PNG written atomically (temp file in the same folder, then renamed)."""
    import io

    from mission.fileio import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    atomic_write_bytes(Path(path), buf.getvalue())


def run_id(name: str, ctrl: str, seed: int) -> str:
    return f"{name}_{ctrl}" + (f"_s{seed}" if seed != 1 else "")


# ---- worker (spawn-safe: module level, arguments picklable) ---------------------------------------
_PLOT_KEYS = ("t", "pos", "euler", "ref_pos", "ref_att", "cable_angle", "tension")


def job(spec: tuple) -> dict:
    """One run: (scenario name, controller, seed, out dir, duration cap, keep arrays)."""
    name, ctrl, seed, out, duration, keep = spec
    scn = SCENARIOS[name]
    t0 = time.perf_counter()            # wall clock: timing output only
    rec = simulate(scn, ctrl, seed, duration)
    m = metrics(scn, rec)
    if out:
        _write(Path(out) / "runs" / f"{run_id(name, ctrl, seed)}.csv", run_csv(rec))
    res = {"name": name, "ctrl": ctrl, "seed": seed, "metrics": m, "sim_s": float(rec["t"][-1]) if len(rec["t"]) else 0.0,
           "wall_s": time.perf_counter() - t0}
    if keep:
        res["rec"] = {k: rec[k] for k in _PLOT_KEYS}
    return res


def run_jobs(specs: list[tuple], workers: int = 1, progress=None) -> list[dict]:
    """Run job specs, in a spawn pool when ``workers`` > 1; ``progress(result, i, n)`` per finished run."""
    results: list[dict] = []
    n = len(specs)
    if workers <= 1 or n <= 1:
        for spec in specs:
            r = job(spec)
            results.append(r)
            if progress:
                progress(r, len(results), n)
        return results
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    # longest first keeps both workers busy to the end
    order = sorted(range(n), key=lambda i: -_cost(specs[i]))
    with ctx.Pool(processes=workers) as pool:
        for r in pool.imap_unordered(job, [specs[i] for i in order], chunksize=1):
            results.append(r)
            if progress:
                progress(r, len(results), n)
    return results


def _cost(spec) -> float:
    scn = SCENARIOS[spec[0]]
    d = scn.duration if spec[4] is None else min(spec[4], scn.duration)
    return (d + scn.warmup) * (2.5 if scn.noise_ts > 0 else 1.0)


# ---- figures --------------------------------------------------------------------------------------
# (figure number, scenario, axis, title)
FIGURES = [(2, "4.1-phi0.04", "phi", "phi for 0.04 rad setpoint"),
           (3, "4.1-phi0.04", "theta", "theta for 0.04 rad setpoint"),
           (4, "4.1-phi0.04", "psi", "psi for 0.04 rad setpoint"),
           (5, "4.1-phi0.04", "Z", "Z for 0.04 rad setpoint"),
           (6, "4.1-phi0.4", "phi", "phi for 0.4 rad setpoint"),
           (7, "4.1-phi0.4", "theta", "theta for 0.4 rad setpoint"),
           (8, "4.1-phi0.4", "psi", "psi for 0.4 rad setpoint"),
           (9, "4.1-phi0.4", "Z", "Z for 0.4 rad setpoint"),
           (10, "4.2-x0.1", "Y", "Y for 0.1 setpoint"), (11, "4.2-x0.1", "Z", "Z for 0.1 setpoint"),
           (12, "4.2-x0.1", "X", "X for 0.1 setpoint"),
           (13, "4.2-x0.3", "Y", "Y for 0.3 setpoint"), (14, "4.2-x0.3", "Z", "Z for 0.3 setpoint"),
           (15, "4.2-x0.3", "X", "X for 0.3 setpoint"),
           (16, "4.2-x0.4", "Y", "Y for 0.4 setpoint"), (17, "4.2-x0.4", "Z", "Z for 0.4 setpoint"),
           (18, "4.2-x0.4", "X", "X for 0.4 setpoint"),
           (19, "4.3-ts0.1", "X", "X for 0.1 sample time"), (20, "4.3-ts0.1", "Y", "Y for 0.1 sample time"),
           (21, "4.3-ts0.1", "Z", "Z for 0.1 sample time"),
           (22, "4.3-ts0.005", "X", "X for 0.005 sample time"),
           (23, "4.3-ts0.005", "Y", "Y for 0.005 sample time"),
           (24, "4.3-ts0.005", "Z", "Z for 0.005 sample time")]
# the second reading of 4.1 (canister in the water from t = 0, current from 10 s)
FIGURES_W = [(f"4.{n}w", n, name.replace("4.1-", "4.1w-"), ax, title + " (canister in water, current at 10 s)")
             for n, name, ax, title in FIGURES if name.startswith("4.1-")]
UNIT = {"phi": "rad", "theta": "rad", "psi": "rad", "X": "m", "Y": "m", "Z": "m"}
FRAME = {"phi": "", "theta": "", "psi": "", "X": " in E-frame", "Y": " in E-frame", "Z": " in E-frame"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_figure(num, scn_name, axis, title, recs: dict, path: Path) -> None:
    """``num``: the thesis figure number (int) or a label such as "4.2w"."""
    plt = _plt()
    scn = SCENARIOS[scn_name]
    fig, ax = plt.subplots(figsize=(6.0, 3.3))
    ref_drawn = False
    for ctrl in CONTROLLERS:
        rec = recs.get(ctrl)
        if rec is None:
            continue
        y, r = axis_signal(rec, axis)
        ax.plot(rec["t"], y, color=COLOR[ctrl], lw=1.1, label=LABEL[ctrl])
        if not ref_drawn and np.any(np.isfinite(r)):
            ax.plot(rec["t"], r, "k--", lw=0.8, label="set-point")
            ref_drawn = True
    if scn.t_dist > 0:
        what = {"4.1": "canister dipped", "4.1w": "current on", "4.2": "wind + current on", "4.3": "descent (dip)"}.get(scn.group, "")
        ax.axvline(scn.t_dist, color="0.5", lw=0.7, ls=":")
        ax.text(scn.t_dist, ax.get_ylim()[1], " " + what, fontsize=7, va="top", color="0.35")
    ax.set_title(f"Fig. 4.{num}: {title}" if isinstance(num, int) else f"Fig. {num}: {title}", fontsize=10)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{axis}{FRAME[axis]} ({UNIT[axis]})")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    save_fig(fig, path)
    plt.close(fig)


def plot_hold(recs: dict, path: Path) -> None:
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(8.0, 3.0), sharey=True)
    for k, name in enumerate(("hold-full", "hold-empty")):
        for ctrl in CONTROLLERS:
            rec = recs.get((name, ctrl))
            if rec is None:
                continue
            e = np.hypot(rec["pos"][:, 0] - rec["ref_pos"][:, 0], rec["pos"][:, 1] - rec["ref_pos"][:, 1])
            axs[k].plot(rec["t"], e * 100, color=COLOR[ctrl], lw=1.0, label=LABEL[ctrl])
        axs[k].set_title(f"60 s hold, canister {name.split('-')[1]}", fontsize=9)
        axs[k].set_xlabel("t (s)")
        axs[k].grid(True, lw=0.3)
    axs[0].set_ylabel("horizontal error (cm)")
    axs[0].legend(fontsize=8)
    fig.tight_layout()
    save_fig(fig, path)
    plt.close(fig)


def plot_sweep(rows: list[dict], group: str, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    for ctrl in CONTROLLERS:
        pts = sorted((SCENARIOS[r["name"]].size, r["metrics"]) for r in rows
                     if r["ctrl"] == ctrl and SCENARIOS[r["name"]].group == group and r["seed"] == 1)
        if not pts:
            continue
        xs = [p[0] for p in pts]
        if group == "sweep-x":
            ys = [p[1]["axes"]["X"]["max_pre"] / max(p[0], 1e-9) for p in pts]
            ylabel = "max |X error| before 12 s / step"
        else:
            ys = [p[1]["axes"]["phi"]["max_pre"] / max(p[0], 1e-9) for p in pts]
            ylabel = "max |phi error| before 10 s / set-point"
        ax.plot(xs, ys, "-o", color=COLOR[ctrl], ms=3, label=LABEL[ctrl])
        bad = [(x, y) for (x, m), y in zip(pts, ys) if not m["stable"]]
        if bad:
            ax.plot([b[0] for b in bad], [min(b[1], 3.0) for b in bad], "x", color=COLOR[ctrl], ms=9, mew=2)
    ax.set_xlabel("X step (m)" if group == "sweep-x" else "phi set-point (rad)")
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_ylim(0, 3.0)
    ax.set_title(("X-step sweep (4.2 conditions)" if group == "sweep-x" else "phi sweep (4.1w conditions)")
                 + ": x = unstable", fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_fig(fig, path)
    plt.close(fig)


# ---- tables ---------------------------------------------------------------------------------------
METRIC_COLS = ("rise", "overshoot", "settle", "iae", "rms", "max", "iae_pre", "iae_post", "max_post", "hf_rms",
               "noise_rms")
RUN_COLS = ("max_swing", "max_tension", "max_tilt", "max_h_err", "rms_h_err", "t_wet", "fill_ml", "stable",
            "settled", "reason")


def _f(v, nd=4):
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.{nd}g}"


def metrics_csv(results: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scenario", "controller", "seed", "axis", *METRIC_COLS, *RUN_COLS, "wall_s"])
    for r in sorted(results, key=_sort_key):
        m = r["metrics"]
        for ax, am in m["axes"].items():
            w.writerow([r["name"], r["ctrl"], r["seed"], ax, *[_num(am[c]) for c in METRIC_COLS],
                        *[_num(m[c]) for c in RUN_COLS], f"{r['wall_s']:.2f}"])
    return buf.getvalue()


def _num(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, str):
        return v
    return "" if not math.isfinite(v) else f"{v:.6g}"


def _sort_key(r):
    names = list(SCENARIOS)
    return (names.index(r["name"]), CONTROLLERS.index(r["ctrl"]), r["seed"])


def metrics_md(results: list[dict], seed: int = 1) -> str:
    rows = [r for r in sorted(results, key=_sort_key) if r["seed"] == seed]
    L = ["| scenario | ctrl | axis | rise (s) | overshoot | settle (s) | IAE | RMS | max | IAE after dist. "
         "| max after dist. | osc. RMS | noise-induced RMS | max swing (rad) | max tension (N) | stable |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        for k, (ax, am) in enumerate(m["axes"].items()):
            over = "—" if not math.isfinite(am["overshoot"]) else f"{am['overshoot'] * 100:.1f} %"
            tail = ([_f(m["max_swing"], 3), _f(m["max_tension"], 3),
                     _f(m["stable"]) + ("" if m["stable"] else f" ({m['reason']})")] if k == 0 else ["", "", ""])
            L.append(f"| {r['name'] if k == 0 else ''} | {LABEL[r['ctrl']] if k == 0 else ''} | {ax} | "
                     f"{_f(am['rise'], 3)} | {over} | {_f(am['settle'], 3)} | {_f(am['iae'])} | {_f(am['rms'])} | "
                     f"{_f(am['max'])} | {_f(am['iae_post'])} | {_f(am['max_post'])} | {_f(am['hf_rms'])} | "
                     f"{_f(am['noise_rms'])} | "
                     + " | ".join(tail) + " |")
    return "\n".join(L) + "\n"


def monte_carlo_md(results: list[dict]) -> str:
    """mean ± std (min..max) over seeds of every metric of the noisy scenarios."""
    groups: dict = {}
    for r in results:
        if SCENARIOS[r["name"]].noisy:
            groups.setdefault((r["name"], r["ctrl"]), []).append(r)
    if not groups or max(len(v) for v in groups.values()) < 2:
        return ""
    L = ["| scenario | ctrl | axis | seeds | IAE | RMS | max | osc. RMS | noise-induced RMS | max swing (rad) "
         "| max tension (N) | stable |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def ms(vals):
        v = np.array([x for x in vals if math.isfinite(x)])
        if not len(v):
            return "—"
        return f"{v.mean():.4g} ± {v.std(ddof=1) if len(v) > 1 else 0.0:.2g} ({v.min():.3g}..{v.max():.3g})"
    for (name, ctrl) in sorted(groups, key=lambda k: (list(SCENARIOS).index(k[0]), CONTROLLERS.index(k[1]))):
        rs = groups[(name, ctrl)]
        for k, ax in enumerate(rs[0]["metrics"]["axes"]):
            cols = ("iae", "rms", "max", "hf_rms", "noise_rms")
            vals = {c: [r["metrics"]["axes"][ax][c] for r in rs] for c in cols}
            tail = ([ms([r["metrics"]["max_swing"] for r in rs]), ms([r["metrics"]["max_tension"] for r in rs]),
                     f"{sum(r['metrics']['stable'] for r in rs)}/{len(rs)}"] if k == 0 else ["", "", ""])
            L.append(f"| {name if k == 0 else ''} | {LABEL[ctrl] if k == 0 else ''} | {ax} | {len(rs)} | "
                     + " | ".join(ms(vals[c]) for c in cols) + " | " + " | ".join(tail) + " |")
    return "\n".join(L) + "\n"


def hold_md(results: list[dict]) -> str:
    rows = [r for r in sorted(results, key=_sort_key) if SCENARIOS[r["name"]].group == "hold" and r["seed"] == 1]
    if not rows:
        return ""
    L = ["| scenario | ctrl | horiz. RMS (cm) | horiz. max (cm) | horiz. RMS t>10 s (cm) | Z RMS (cm) | "
         "max swing (rad) | max tension (N) | fill at end (ml) | stable |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        L.append(f"| {r['name']} | {LABEL[r['ctrl']]} | {m['rms_h_err'] * 100:.2f} | {m['max_h_err'] * 100:.2f} | "
                 f"{m.get('rms_h_err_late', math.nan) * 100:.2f} | {m['axes']['Z']['rms'] * 100:.2f} | "
                 f"{m['max_swing']:.3f} | {m['max_tension']:.3f} | {m['fill_ml']:.0f} | {_f(m['stable'])} |")
    return "\n".join(L) + "\n"


def sweep_limits(results: list[dict]) -> dict:
    """{(group, ctrl): (largest size with it and every smaller size stable, first unstable size)}."""
    out = {}
    for group in ("sweep-x", "sweep-phi"):
        for ctrl in CONTROLLERS:
            pts = sorted((SCENARIOS[r["name"]].size, r["metrics"]["stable"]) for r in results
                         if r["ctrl"] == ctrl and SCENARIOS[r["name"]].group == group and r["seed"] == 1)
            if not pts:
                continue
            last_ok, first_bad = math.nan, math.nan
            for s, ok in pts:
                if ok and not math.isfinite(first_bad):
                    last_ok = s
                elif not ok and not math.isfinite(first_bad):
                    first_bad = s
            out[(group, ctrl)] = (last_ok, first_bad)
    return out


def sweep_md(results: list[dict]) -> str:
    L = []
    for group in ("sweep-x", "sweep-phi"):
        rows = [r for r in sorted(results, key=_sort_key) if SCENARIOS[r["name"]].group == group and r["seed"] == 1]
        if not rows:
            continue
        ax = "X" if group == "sweep-x" else "phi"
        unit = "m" if group == "sweep-x" else "rad"
        L += [f"**{group}** ({'X step, 4.2 conditions' if group == 'sweep-x' else 'phi set-point, 4.1w conditions'})", "",
              f"| size ({unit}) | ctrl | rise (s) | overshoot | settle (s) | max {ax} err before dist. | "
              "max swing (rad) | max tension (N) | max tilt (rad) | stable | settled |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(rows, key=lambda r: (SCENARIOS[r["name"]].size, CONTROLLERS.index(r["ctrl"]))):
            m = r["metrics"]
            am = m["axes"][ax]
            over = "—" if not math.isfinite(am["overshoot"]) else f"{am['overshoot'] * 100:.1f} %"
            L.append(f"| {SCENARIOS[r['name']].size:g} | {LABEL[r['ctrl']]} | {_f(am['rise'], 3)} | {over} | "
                     f"{_f(am['settle'], 3)} | {_f(am['max_pre'])} | {_f(m['max_swing'], 3)} | "
                     f"{_f(m['max_tension'], 3)} | {_f(m['max_tilt'], 3)} | "
                     f"{_f(m['stable']) + ('' if m['stable'] else ' (' + m['reason'] + ')')} | {_f(m['settled'])} |")
        L.append("")
        lim = sweep_limits(results)
        for ctrl in CONTROLLERS:
            if (group, ctrl) in lim:
                ok, bad = lim[(group, ctrl)]
                L.append(f"- {LABEL[ctrl]}: stable up to {_f(ok)} {unit}" +
                         (f", first unstable at {_f(bad)} {unit}" if math.isfinite(bad) else " (whole sweep stable)"))
        L.append("")
    return "\n".join(L)


# ---- the thesis' claims ---------------------------------------------------------------------------
def _get(results, name, ctrl, seed=1):
    for r in results:
        if r["name"] == name and r["ctrl"] == ctrl and r["seed"] == seed:
            return r["metrics"]
    return None


def _mean_over_seeds(results, name, ctrl, ax, key):
    v = [r["metrics"]["axes"][ax][key] for r in results if r["name"] == name and r["ctrl"] == ctrl]
    v = [x for x in v if math.isfinite(x)]
    return float(np.mean(v)) if v else math.nan


ON_PAR = 1.5     # IAE ratio within [1/1.5, 1.5]: "on par"


def claims(results: list[dict]) -> list[dict]:
    """Each thesis claim with the numbers that decide it and a verdict (reproduced / not / partly)."""
    out = []

    def add(cid, claim, verdict, numbers):
        out.append({"id": cid, "claim": claim, "verdict": verdict, "numbers": numbers})

    def ratio(a, b):
        return a / b if b > 0 else math.inf

    # 4.1, both readings: "4.1" dip by descent, "4.1w" canister in the water from t = 0, current at 10 s
    for pre, reading in (("4.1", "dip by descent at 10 s"), ("4.1w", "in water from 0 s, current at 10 s")):
        if not all(_get(results, f"{pre}-phi{p:g}", c) for p in (0.04, 0.4) for c in CONTROLLERS):
            continue
        nums, better = [], []
        for p in (0.04, 0.4):
            P, A = _get(results, f"{pre}-phi{p:g}", "PID"), _get(results, f"{pre}-phi{p:g}", "ADRC")
            a, b = A["axes"]["phi"], P["axes"]["phi"]
            better.append(a["iae_pre"] < b["iae_pre"])
            nums.append(f"phi {p:g}: IAE 0-10 s ADRC {a['iae_pre']:.4g} vs PID {b['iae_pre']:.4g} rad s; "
                        f"rise {_f(a['rise'], 3)} vs {_f(b['rise'], 3)} s, overshoot {a['overshoot'] * 100:.1f} vs "
                        f"{b['overshoot'] * 100:.1f} %, settle {_f(a['settle'], 3)} vs {_f(b['settle'], 3)} s")
        add(f"{pre}a", f"PD-ADRC follows the desired phi better [{reading}]", _verdict(better), nums)
        nums, weaker = [], []
        for p in (0.04, 0.4):
            P, A = _get(results, f"{pre}-phi{p:g}", "PID"), _get(results, f"{pre}-phi{p:g}", "ADRC")
            for ax in ("theta", "psi"):
                weaker.append(A["axes"][ax]["iae_pre"] > P["axes"][ax]["iae_pre"])
                nums.append(f"phi {p:g}, {ax}: IAE 0-10 s ADRC {A['axes'][ax]['iae_pre']:.3g} vs PID "
                            f"{P['axes'][ax]['iae_pre']:.3g} rad s (max {A['axes'][ax]['max_pre']:.3g} vs "
                            f"{P['axes'][ax]['max_pre']:.3g} rad)")
        add(f"{pre}b", f"PD-ADRC is somewhat weaker at holding theta = psi = 0 [{reading}]", _verdict(weaker), nums)
        nums, ok = [], []
        for p in (0.04, 0.4):
            P, A = _get(results, f"{pre}-phi{p:g}", "PID"), _get(results, f"{pre}-phi{p:g}", "ADRC")
            if A["ditched"] or P["ditched"]:
                nums.append(f"phi {p:g}: " + "; ".join(f"{LABEL[c]} {m['reason']}" for c, m in
                                                        (("PID", P), ("ADRC", A)) if m["ditched"]))
            for ax in ("phi", "theta", "Z", "psi"):
                a, b = A["axes"][ax]["iae_post"], P["axes"][ax]["iae_post"]
                want = a > b if ax == "psi" else a < b
                ok.append(want and not A["ditched"] and not P["ditched"])
                nums.append(f"phi {p:g}, {ax}: IAE after 10 s ADRC {a:.3g} vs PID {b:.3g} "
                            f"(max {A['axes'][ax]['max_post']:.3g} vs {P['axes'][ax]['max_post']:.3g})")
        add(f"{pre}c", f"PD-ADRC rejects the water current better on every coordinate except psi [{reading}]",
            _verdict(ok), nums)
    # 4.2
    have42 = all(_get(results, f"4.2-x{x:g}", c) for x in (0.1, 0.3, 0.4) for c in CONTROLLERS)
    if have42:
        nums, par, detail = [], [], []
        for x in (0.1, 0.3):
            P, A = _get(results, f"4.2-x{x:g}", "PID"), _get(results, f"4.2-x{x:g}", "ADRC")
            for ax in ("X", "Y", "Z"):
                rr = ratio(P["axes"][ax]["iae"], A["axes"][ax]["iae"])
                # on par: IAE within a factor 1.5, or peak errors differing by < 10 % of the step (the
                # difference is then invisible at the scale of the thesis' plots)
                par.append(1 / ON_PAR <= rr <= ON_PAR or abs(P["axes"][ax]["max"] - A["axes"][ax]["max"]) < 0.1 * x)
                detail.append((ax == "X") == (rr > 1.0))
                nums.append(f"x {x:g}, {ax}: IAE PID {P['axes'][ax]['iae']:.3g} vs ADRC {A['axes'][ax]['iae']:.3g} m s "
                            f"(PID/ADRC {rr:.2f}; max {P['axes'][ax]['max']:.3g} vs {A['axes'][ax]['max']:.3g} m)")
            px, ax_ = P["axes"]["X"], A["axes"]["X"]
            nums.append(f"x {x:g}, X step: rise PID {_f(px['rise'], 3)} / ADRC {_f(ax_['rise'], 3)} s, overshoot "
                        f"{px['overshoot'] * 100:.1f} / {ax_['overshoot'] * 100:.1f} %, settle {_f(px['settle'], 3)} / "
                        f"{_f(ax_['settle'], 3)} s")
        add("4.2a", "at 0.1 and 0.3 m both are on par (PID worse in X, better in Y and Z)",
            _verdict(par) + ("" if all(detail) else "; the finer X-worse/Y,Z-better ranking: " + _verdict(detail)),
            nums)
        P, A = _get(results, "4.2-x0.4", "PID"), _get(results, "4.2-x0.4", "ADRC")
        lim = sweep_limits(results)
        nums = [f"x 0.4: PID stable {_f(P['stable'])}, ADRC stable {_f(A['stable'])}; max |X error| PID "
                f"{P['axes']['X']['max']:.3g} / ADRC {A['axes']['X']['max']:.3g} m, overshoot "
                f"{P['axes']['X']['overshoot'] * 100:.1f} / {A['axes']['X']['overshoot'] * 100:.1f} %, osc. RMS "
                f"{P['axes']['X']['hf_rms']:.3g} / {A['axes']['X']['hf_rms']:.3g} m"]
        okp = (not P["stable"]) and A["stable"]
        if ("sweep-x", "PID") in lim and ("sweep-x", "ADRC") in lim:
            lp, la = lim[("sweep-x", "PID")], lim[("sweep-x", "ADRC")]
            nums.append(f"X-step sweep: PID stable up to {_f(lp[0])} m (first unstable {_f(lp[1])}), "
                        f"ADRC up to {_f(la[0])} m (first unstable {_f(la[1])})")
            pl = lp[1] if math.isfinite(lp[1]) else math.inf
            al = la[1] if math.isfinite(la[1]) else math.inf
            okp = okp or (pl <= 0.6 and al > pl)
        add("4.2b", "beyond 0.4 m the PID fails while the PD-ADRC still balances (large oscillations)",
            "reproduced" if okp else "not reproduced", nums)
    # 4.3 (means over the seeds; "noise-induced" = noisy minus the noise-free run, same controller)
    have43 = all(_get(results, f"4.3-ts{ts:g}", c) for ts in (0.1, 0.005) for c in CONTROLLERS)
    if have43:
        def row(ts, ax):
            g = lambda c, k: _mean_over_seeds(results, f"4.3-ts{ts:g}", c, ax, k)
            return {k: (g("PID", k), g("ADRC", k)) for k in ("iae", "hf_rms", "noise_rms", "max")}
        nums = {0.1: [], 0.005: []}
        par, worse = [], []
        for ts in (0.1, 0.005):
            for ax in ("X", "Y", "Z"):
                v = row(ts, ax)
                (p, a), (ph, ah), (pn, an) = v["iae"], v["hf_rms"], v["noise_rms"]
                key = (pn, an) if math.isfinite(pn) and math.isfinite(an) else (ph, ah)
                if ts == 0.1:
                    par.append(1 / ON_PAR <= ratio(*key) <= ON_PAR)
                else:
                    worse.append(ratio(*key) > 1.2)
                nums[ts].append(f"Ts {ts:g}, {ax}: noise-induced RMS PID {pn * 1000:.3g} vs ADRC {an * 1000:.3g} mm "
                                f"(PID/ADRC {ratio(pn, an):.2f}); IAE PID {p:.3g} vs ADRC {a:.3g} m s "
                                f"(PID/ADRC {ratio(p, a):.2f}); osc. RMS PID {ph * 1000:.3g} vs ADRC {ah * 1000:.3g} mm")
        add("4.3a", "at noise sample time 0.1 s both have almost the same performance", _verdict(par), nums[0.1])
        add("4.3b", "at 0.005 s the PID is noticeably worse (small oscillations the PD-ADRC does not show)",
            _verdict(worse), nums[0.005])
    return out


def _verdict(flags: list[bool]) -> str:
    if flags and all(flags):
        return "reproduced"
    if any(flags):
        return f"partly reproduced ({sum(flags)}/{len(flags)} comparisons)"
    return "not reproduced"


def claims_md(results: list[dict]) -> str:
    L = []
    for c in claims(results):
        L.append(f"- **{c['id']}** — *{c['claim']}*: **{c['verdict']}**")
        L += [f"  - {n}" for n in c["numbers"]]
    return "\n".join(L) + "\n"


# ---- CLI ------------------------------------------------------------------------------------------
def configure(p) -> None:
    p.add_argument("--out", default="build/experiments", help="output folder (default build/experiments)")
    p.add_argument("--only", action="append", metavar="NAME",
                   help="scenario or group: 4.1, 4.2, 4.3, hold, sweep-x, sweep-phi, thesis, sweep, all, "
                        "a name such as 4.2-x0.3, or a prefix ending in * (repeatable, comma-separated)")
    p.add_argument("--seeds", type=int, default=1, help="noise seeds for the 4.3 scenarios (Monte Carlo)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (spawn)")
    p.add_argument("--duration", type=float, default=None, help="cap every run's duration (s of sim time)")
    p.add_argument("--docs", default=None, metavar="DIR",
                   help="also write the figures and tables there (e.g. docs/experiments)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args) -> int:
    try:
        scns = select(args.only)
    except KeyError as e:
        print(f"experiments: {e.args[0]}", file=sys.stderr)
        return 2
    if args.seeds < 1 or args.workers < 1:
        print("experiments: --seeds and --workers must be >= 1", file=sys.stderr)
        return 2
    out = Path(args.out)
    res = execute(scns, out, seeds=args.seeds, workers=args.workers, duration=args.duration,
                  docs=Path(args.docs) if args.docs else None, quiet=args.quiet)
    bad = [r for r in res["results"] if not r["metrics"]["stable"]]
    if not args.quiet:
        print(f"experiments: {len(res['results'])} runs in {res['wall_s']:.1f} s wall "
              f"({args.workers} worker{'s' if args.workers > 1 else ''}); {len(bad)} unstable; "
              f"tables in {out}/metrics.md, claims in {out}/claims.md")
    return 0


def execute(scns: list[Scenario], out: Path, seeds: int = 1, workers: int = 1, duration: float | None = None,
            docs: Path | None = None, quiet: bool = False) -> dict:
    """Run scenarios (both controllers; noisy ones over ``seeds`` seeds), write CSVs, figures, tables."""
    figs_needed = {f[1] for f in FIGURES} | {f[2] for f in FIGURES_W} | {"hold-full", "hold-empty", "4.3-clean"}
    specs = []
    for s in scns:
        for ctrl in CONTROLLERS:
            for seed in (range(1, seeds + 1) if s.noisy else (1,)):
                specs.append((s.name, ctrl, seed, str(out), duration,
                              s.group == "4.3" or (seed == 1 and s.name in figs_needed)))
    t0 = time.perf_counter()

    def progress(r, i, n):
        if quiet:
            return
        m = r["metrics"]
        print(f"[{i:3d}/{n}] {r['name']:<16s} {LABEL[r['ctrl']]:<7s} seed {r['seed']:<3d} "
              f"{r['sim_s']:5.1f} s sim in {r['wall_s']:5.1f} s  "
              f"{'stable' if m['stable'] else 'UNSTABLE (' + m['reason'] + ')'}   "
              f"[elapsed {time.perf_counter() - t0:6.1f} s]", flush=True)
    results = run_jobs(specs, workers, progress)
    for r in results:       # late-window hold error
        if SCENARIOS[r["name"]].group == "hold":
            r["metrics"]["rms_h_err_late"] = _late_rms(out, r)
    noise_induced(results)
    wall = time.perf_counter() - t0
    dests = [out] + ([docs] if docs else [])
    recs = {(r["name"], r["ctrl"]): r["rec"] for r in results if "rec" in r}
    for d in dests:
        for num, name, axis, title in FIGURES:
            pair = {c: recs[(name, c)] for c in CONTROLLERS if (name, c) in recs}
            if pair:
                plot_figure(num, name, axis, title, pair, d / f"fig_4_{num:02d}.png")
        for label, num, name, axis, title in FIGURES_W:
            pair = {c: recs[(name, c)] for c in CONTROLLERS if (name, c) in recs}
            if pair:
                plot_figure(label, name, axis, title, pair, d / f"fig_4_{num:02d}w.png")
        if any(k[0].startswith("hold") for k in recs):
            plot_hold(recs, d / "fig_hold.png")
        for g in ("sweep-x", "sweep-phi"):
            if any(SCENARIOS[r["name"]].group == g for r in results):
                plot_sweep(results, g, d / f"fig_{g.replace('-', '_')}.png")
        _write(d / "metrics.csv", metrics_csv(results))
        _write(d / "metrics.md", "# Metrics (seed 1)\n\n" + metrics_md(results) + _explain())
        mc = monte_carlo_md(results)
        if mc:
            _write(d / "monte_carlo.md", f"# Monte Carlo over {seeds} noise seeds: mean ± std (min..max)\n\n" + mc)
        hm = hold_md(results)
        if hm:
            _write(d / "hold.md", "# 60 s hold over the sample point, canister in the current\n\n" + hm)
        sm = sweep_md(results)
        if sm:
            _write(d / "sweep.md", "# Set-point sweeps\n\n" + sm)
        _write(d / "claims.md", "# The thesis' claims against the metrics\n\n" + claims_md(results))
    return {"results": results, "wall_s": wall}


def noise_induced(results: list[dict]) -> None:
    """Per axis, the RMS of the noisy 4.3 run's position minus the noise-free run's (same controller):
    what the noise alone does. Stored as ``noise_rms``; the arrays of seeds > 1 are then dropped."""
    clean = {r["ctrl"]: r.get("rec") for r in results if r["name"] == "4.3-clean"}
    for r in results:
        scn = SCENARIOS[r["name"]]
        if scn.noisy and r.get("rec") is not None and clean.get(r["ctrl"]) is not None:
            a, b = r["rec"], clean[r["ctrl"]]
            n = min(len(a["t"]), len(b["t"]))
            for k, ax in enumerate("XYZ"):
                d = a["pos"][:n, k] - b["pos"][:n, k]
                r["metrics"]["axes"][ax]["noise_rms"] = float(np.sqrt(np.mean(d ** 2))) if n else math.nan
        if r["seed"] != 1:
            r.pop("rec", None)


def _late_rms(out: Path, r) -> float:
    rec = r.get("rec")
    if rec is None:
        return math.nan
    m = rec["t"] > 10.0
    e = np.hypot(rec["pos"][m, 0] - rec["ref_pos"][m, 0], rec["pos"][m, 1] - rec["ref_pos"][m, 1])
    return float(np.sqrt(np.mean(e ** 2))) if len(e) else math.nan


def _explain() -> str:
    return ("\nColumns: rise 10→90 %, overshoot and settling (5 % band) of the commanded step over the window "
            "before the disturbance (4.1: φ over 0–10 s; 4.2: X over 0–12 s; 4.3: X, Y over 2–10 s, Z from 10 s); "
            "IAE = ∫|e|dt, RMS and max of e = set-point − actual over the whole run; 'after dist.' from the "
            "disturbance onset (4.1 dip at 10 s, 4.2 wind/current at 12 s, 4.3 descent at 10 s); osc. RMS = RMS of "
            "e minus its 1 s moving average (the small fast oscillations). Swing = cable angle from the vertical; "
            "tension sampled at 100 Hz. Stable: finite, |φ|, |θ| < 1.2 rad, |Z error| < 1 m, horizontal error "
            "< max(2 m, 2 × step) (position scenarios), quad never on the water.\n")


def bench_experiments(quick: bool = False) -> dict:
    """Wall time of the full experiment set (one seed, 2 workers) into a temporary folder;
    ``quick``: the 4.2 0.1 m scenario only, 14 s."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        if quick:
            execute(select(["4.2-x0.1"]), Path(d), workers=1, duration=14.0, quiet=True)
        else:
            execute(select(["all"]), Path(d), workers=2, quiet=True)
        return {"experiments_s": round(time.perf_counter() - t0, 1), "experiments_quick": bool(quick)}


if __name__ == "__main__":  # pragma: no cover
    import argparse

    ap = argparse.ArgumentParser(prog="python -m autopilot.experiments")
    configure(ap)
    sys.exit(run(ap.parse_args()))
