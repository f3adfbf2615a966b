"""The numbers of a recorded run: step response (rise, overshoot, settling), IAE, RMS, the
"small oscillations" (HF RMS), per-run quantities (swing, tension, tilt, wetting, stability), and
the ones across runs (noise-induced error, late hold error, sweep stability limits).

Errors are e = set-point - actual per axis: X, Y, Z in m (ENU world), phi, theta, psi in rad;
IAE in m s or rad s; times in s of sim time.
"""
from __future__ import annotations

import math

import numpy as np

from physics.geometry import wrap_pi
from slung_sitl.experiments.scenarios import CONTROLLERS, SCENARIOS, Scenario, step_spec

TILT_BOUND = 1.2            # rad: beyond it a run counts as unstable
Z_BOUND = 1.0               # m: altitude error bound for stability
AXES = {"attitude": ("phi", "theta", "psi", "Z"), "step": ("X", "Y", "Z"),
        "trajectory": ("X", "Y", "Z"), "hold": ("X", "Y", "Z")}     # the axes scored per scenario kind


def trapz(y, t) -> float:
    """Trapezoidal integral of y over t (0 for fewer than two samples)."""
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


def hf_rms(t, e, window=1.0) -> float:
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


def axis_signal(rec, axis):
    """(actual, reference) arrays of an axis."""
    if axis in ("X", "Y", "Z"):
        i = "XYZ".index(axis)
        return rec["pos"][:, i], rec["ref_pos"][:, i]
    i = ("phi", "theta", "psi").index(axis)
    return rec["euler"][:, i], rec["ref_att"][:, i]


def metrics(scn: Scenario, rec) -> dict:
    """Per-axis (``axes``) and per-run metrics of one recorded run (see ``simulate.simulate``)."""
    out: dict = {"axes": {ax: axis_metrics(scn, rec, ax) for ax in AXES[scn.kind]}}
    out.update(run_quantities(scn, rec))
    stable, why = _stability(scn, rec, out)
    out["stable"] = stable
    if not stable and not out["reason"]:
        out["reason"] = why
    out["settled"] = bool(_settled_at_end(scn, rec) and stable and rec["_t_end"] >= rec["_duration"] - 1e-6)
    return out


def axis_metrics(scn: Scenario, rec, ax: str) -> dict:
    """IAE, RMS, max of the error over the run and before/after the disturbance onset, HF RMS, and
    the step response where the axis is commanded a step (NaN where not applicable)."""
    t = rec["t"]
    y, r = axis_signal(rec, ax)
    e = r - y
    if ax == "psi":
        e = wrap_pi(e)
    a = np.abs(e)
    pre = t < scn.t_dist if scn.t_dist > 0 else np.zeros_like(t, bool)
    post = ~pre
    m = {"iae": trapz(a, t), "rms": float(np.sqrt(np.mean(e ** 2))) if len(e) else math.nan,
         "max": float(a.max()) if len(a) else math.nan,
         "iae_pre": trapz(a[pre], t[pre]) if scn.t_dist > 0 else math.nan,
         "max_pre": float(a[pre].max()) if scn.t_dist > 0 and pre.any() else math.nan,
         "iae_post": trapz(a[post], t[post]) if scn.t_dist > 0 else math.nan,
         "max_post": float(a[post].max()) if scn.t_dist > 0 and post.any() else math.nan,
         "hf_rms": hf_rms(t, e), "noise_rms": math.nan, "rise": math.nan, "overshoot": math.nan, "settle": math.nan}
    step = step_spec(scn, ax)
    if step is not None:
        y0, y1, t0, t1 = step
        m["rise"], m["overshoot"], m["settle"] = step_metrics(t, y, y0, y1, t0, t1)
    return m


def run_quantities(scn: Scenario, rec) -> dict:
    """Whole-run maxima (swing rad, tension N, tilt rad, horizontal and Z error m), horizontal RMS,
    the time the canister first got wet (s), the fill at the end (ml) and the watch's flags."""
    t = rec["t"]
    tilt = np.max(np.abs(rec["euler"][:, :2])) if len(t) else math.nan
    hz = np.hypot(rec["pos"][:, 0] - rec["ref_pos"][:, 0], rec["pos"][:, 1] - rec["ref_pos"][:, 1])
    ez = np.abs(rec["pos"][:, 2] - rec["ref_pos"][:, 2])
    depth = scn.surface - (rec["load_pos"][:, 2] - rec["_r_load"])      # canister bottom below the surface
    wet = np.nonzero(depth > 0)[0]
    return {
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
    }


def _stability(scn: Scenario, rec, out: dict) -> tuple[bool, str]:
    """Stable: finite, not stopped, |phi|, |theta| < TILT_BOUND, |Z error| < Z_BOUND and (position
    scenarios) horizontal error < max(2 m, 2 x step); else why not."""
    finite = bool(np.all(np.isfinite(rec["pos"])) and np.all(np.isfinite(rec["euler"])))
    tilt = out["max_tilt"]
    hbound = max(2.0, 2.0 * scn.size) if scn.kind != "attitude" else math.inf
    stable = (finite and not rec["_ditched"] and not rec["_diverged"] and tilt < TILT_BOUND
              and out["max_z_err"] < Z_BOUND and (scn.kind == "attitude" or out["max_h_err"] < hbound))
    why = ("non-finite state" if not finite else f"tilt {tilt:.2f} rad" if tilt >= TILT_BOUND
           else f"Z error {out['max_z_err']:.2f} m" if out["max_z_err"] >= Z_BOUND
           else f"horizontal error {out['max_h_err']:.2f} m")
    return bool(stable), why


def _settled_at_end(scn: Scenario, rec) -> bool:
    """The last 3 s inside 5 % of the target (commanded axis) / 2 cm or 0.02 rad (held axes; the
    attitude scenarios judge phi only)."""
    t = rec["t"]
    last = t >= (t[-1] - 3.0) if len(t) else t
    ok = True
    for ax in AXES[scn.kind]:
        y, r = axis_signal(rec, ax)
        if scn.kind == "attitude" and ax != "phi":
            continue
        tol = 0.05 * abs(scn.size) if (step_spec(scn, ax) is not None and scn.size) else 0.02
        ok = ok and bool(np.all(np.abs((r - y)[last]) <= max(tol, 0.005)))
    return ok


# ---- across runs ---------------------------------------------------------------------------------
def noise_induced(results: list[dict]) -> None:
    """Per axis, the RMS of the noisy 4.3 run's position minus the noise-free run's (same controller,
    m): what the noise alone does. Stored as the axes' ``noise_rms`` of the noisy runs' metrics."""
    clean = {r["ctrl"]: r.get("rec") for r in results if r["name"] == "4.3-clean"}
    for r in results:
        scn = SCENARIOS[r["name"]]
        if scn.noisy and r.get("rec") is not None and clean.get(r["ctrl"]) is not None:
            a, b = r["rec"], clean[r["ctrl"]]
            n = min(len(a["t"]), len(b["t"]))
            for k, ax in enumerate("XYZ"):
                d = a["pos"][:n, k] - b["pos"][:n, k]
                r["metrics"]["axes"][ax]["noise_rms"] = float(np.sqrt(np.mean(d ** 2))) if n else math.nan


def late_hold_rms(rec) -> float:
    """RMS horizontal error (m) of a hold after t = 10 s (NaN without recorded arrays)."""
    if rec is None:
        return math.nan
    m = rec["t"] > 10.0
    e = np.hypot(rec["pos"][m, 0] - rec["ref_pos"][m, 0], rec["pos"][m, 1] - rec["ref_pos"][m, 1])
    return float(np.sqrt(np.mean(e ** 2))) if len(e) else math.nan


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
