"""The experiments' text files: one CSV per run (the recorded arrays), ``metrics.csv`` and the
Markdown tables (``metrics.md``, ``monte_carlo.md``, ``hold.md``, ``sweep.md``).

Rows in table order (scenario, then controller, then seed), whatever order the runs finished in.
Units as in ``metrics`` (m, rad, s, N; the hold table in cm).
"""
from __future__ import annotations

import csv
import io
import math

import numpy as np

from slung_sitl.experiments.metrics import sweep_limits
from slung_sitl.experiments.scenarios import CONTROLLERS, LABEL, SCENARIOS

# ---- one run -------------------------------------------------------------------------------------
CSV_COLS = (["t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
             "x_ref", "y_ref", "z_ref", "phi_ref", "theta_ref", "psi_ref",
             "phi_d", "theta_d", "psi_d", "U1", "U2", "U3", "U4", "V1", "V2", "V3", "V4",
             "load_x", "load_y", "load_z", "cable_angle", "tension", "vbus", "taut"])


def run_csv(rec) -> str:
    """The recorded arrays of one run as CSV, one row per sample, columns ``CSV_COLS``."""
    cols = [rec["t"][:, None], rec["pos"], rec["vel"], rec["euler"], rec["omega"], rec["ref_pos"],
            rec["ref_att"], rec["attitude_d"], rec["U"], rec["volts"], rec["load_pos"],
            rec["cable_angle"][:, None], rec["tension"][:, None], rec["vbus"][:, None], rec["taut"][:, None]]
    data = np.hstack([np.asarray(c, float).reshape(len(rec["t"]), -1) for c in cols])
    buf = io.StringIO()
    buf.write(",".join(CSV_COLS) + "\n")
    np.savetxt(buf, data, fmt="%.6g", delimiter=",")
    return buf.getvalue()


# ---- all runs ------------------------------------------------------------------------------------
METRIC_COLS = ("rise", "overshoot", "settle", "iae", "rms", "max", "iae_pre", "iae_post", "max_post", "hf_rms",
               "noise_rms")
RUN_COLS = ("max_swing", "max_tension", "max_tilt", "max_h_err", "rms_h_err", "t_wet", "fill_ml", "stable",
            "settled", "reason")

METRICS_NOTE = (
    "\nColumns: rise 10→90 %, overshoot and settling (5 % band) of the commanded step over the window "
    "before the disturbance (4.1: φ over 0–10 s; 4.2: X over 0–12 s; 4.3: X, Y over 2–10 s, Z from 10 s); "
    "IAE = ∫|e|dt, RMS and max of e = set-point − actual over the whole run; 'after dist.' from the "
    "disturbance onset (4.1 dip at 10 s, 4.2 wind/current at 12 s, 4.3 descent at 10 s); osc. RMS = RMS of "
    "e minus its 1 s moving average (the small fast oscillations). Swing = cable angle from the vertical; "
    "tension sampled at 100 Hz. Stable: finite, |φ|, |θ| < 1.2 rad, |Z error| < 1 m, horizontal error "
    "< max(2 m, 2 × step) (position scenarios), quad never on the water.\n")


def fmt(v, nd=4) -> str:
    """A value for Markdown: yes/no, text as is, — for missing or non-finite, else ``nd`` digits."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.{nd}g}"


def _num(v):
    """A value for CSV: 0/1, text as is, empty for non-finite, else 6 digits."""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, str):
        return v
    return "" if not math.isfinite(v) else f"{v:.6g}"


def _sort_key(r):
    names = list(SCENARIOS)
    return (names.index(r["name"]), CONTROLLERS.index(r["ctrl"]), r["seed"])


def _stable_cell(m: dict) -> str:
    return fmt(m["stable"]) + ("" if m["stable"] else f" ({m['reason']})")


def _overshoot_cell(am: dict) -> str:
    return "—" if not math.isfinite(am["overshoot"]) else f"{am['overshoot'] * 100:.1f} %"


def metrics_csv(results: list[dict]) -> str:
    """``metrics.csv``: one row per run and scored axis, every seed, plus the run's wall time."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scenario", "controller", "seed", "axis", *METRIC_COLS, *RUN_COLS, "wall_s"])
    for r in sorted(results, key=_sort_key):
        m = r["metrics"]
        for ax, am in m["axes"].items():
            w.writerow([r["name"], r["ctrl"], r["seed"], ax, *[_num(am[c]) for c in METRIC_COLS],
                        *[_num(m[c]) for c in RUN_COLS], f"{r['wall_s']:.2f}"])
    return buf.getvalue()


def metrics_md(results: list[dict], seed: int = 1) -> str:
    """The per-axis metrics table of one seed (the body of ``metrics.md``)."""
    rows = [r for r in sorted(results, key=_sort_key) if r["seed"] == seed]
    L = ["| scenario | ctrl | axis | rise (s) | overshoot | settle (s) | IAE | RMS | max | IAE after dist. "
         "| max after dist. | osc. RMS | noise-induced RMS | max swing (rad) | max tension (N) | stable |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        for k, (ax, am) in enumerate(m["axes"].items()):
            tail = [fmt(m["max_swing"], 3), fmt(m["max_tension"], 3), _stable_cell(m)] if k == 0 else ["", "", ""]
            L.append(f"| {r['name'] if k == 0 else ''} | {LABEL[r['ctrl']] if k == 0 else ''} | {ax} | "
                     f"{fmt(am['rise'], 3)} | {_overshoot_cell(am)} | {fmt(am['settle'], 3)} | {fmt(am['iae'])} | "
                     f"{fmt(am['rms'])} | {fmt(am['max'])} | {fmt(am['iae_post'])} | {fmt(am['max_post'])} | "
                     f"{fmt(am['hf_rms'])} | {fmt(am['noise_rms'])} | "
                     + " | ".join(tail) + " |")
    return "\n".join(L) + "\n"


def _mean_std_range(vals) -> str:
    v = np.array([x for x in vals if math.isfinite(x)])
    if not len(v):
        return "—"
    return f"{v.mean():.4g} ± {v.std(ddof=1) if len(v) > 1 else 0.0:.2g} ({v.min():.3g}..{v.max():.3g})"


def monte_carlo_md(results: list[dict]) -> str:
    """mean ± std (min..max) over seeds of every metric of the noisy scenarios ("" for one seed)."""
    groups: dict = {}
    for r in sorted(results, key=_sort_key):
        if SCENARIOS[r["name"]].noisy:
            groups.setdefault((r["name"], r["ctrl"]), []).append(r)
    if not groups or max(len(v) for v in groups.values()) < 2:
        return ""
    L = ["| scenario | ctrl | axis | seeds | IAE | RMS | max | osc. RMS | noise-induced RMS | max swing (rad) "
         "| max tension (N) | stable |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ms = _mean_std_range
    for (name, ctrl), rs in groups.items():
        for k, ax in enumerate(rs[0]["metrics"]["axes"]):
            cols = ("iae", "rms", "max", "hf_rms", "noise_rms")
            vals = {c: [r["metrics"]["axes"][ax][c] for r in rs] for c in cols}
            tail = ([ms([r["metrics"]["max_swing"] for r in rs]), ms([r["metrics"]["max_tension"] for r in rs]),
                     f"{sum(r['metrics']['stable'] for r in rs)}/{len(rs)}"] if k == 0 else ["", "", ""])
            L.append(f"| {name if k == 0 else ''} | {LABEL[ctrl] if k == 0 else ''} | {ax} | {len(rs)} | "
                     + " | ".join(ms(vals[c]) for c in cols) + " | " + " | ".join(tail) + " |")
    return "\n".join(L) + "\n"


def hold_md(results: list[dict]) -> str:
    """The 60 s hold table (cm, seed 1; "" without hold runs)."""
    rows = [r for r in sorted(results, key=_sort_key) if SCENARIOS[r["name"]].group == "hold" and r["seed"] == 1]
    if not rows:
        return ""
    L = ["| scenario | ctrl | horiz. RMS (cm) | horiz. max (cm) | horiz. RMS t>10 s (cm) | Z RMS (cm) | "
         "max swing (rad) | max tension (N) | fill at end (ml) | stable |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        L.append(f"| {r['name']} | {LABEL[r['ctrl']]} | {m['rms_h_err'] * 100:.2f} | {m['max_h_err'] * 100:.2f} | "
                 f"{m.get('rms_h_err_late', math.nan) * 100:.2f} | {m['axes']['Z']['rms'] * 100:.2f} | "
                 f"{m['max_swing']:.3f} | {m['max_tension']:.3f} | {m['fill_ml']:.0f} | {fmt(m['stable'])} |")
    return "\n".join(L) + "\n"


def sweep_md(results: list[dict]) -> str:
    """Both sweeps' tables (seed 1) with each controller's stability limit ("" without sweep runs)."""
    L = []
    lim = sweep_limits(results)
    for group in ("sweep-x", "sweep-phi"):
        rows = [r for r in sorted(results, key=_sort_key) if SCENARIOS[r["name"]].group == group and r["seed"] == 1]
        if not rows:
            continue
        ax = "X" if group == "sweep-x" else "phi"
        unit = "m" if group == "sweep-x" else "rad"
        what = "X step, 4.2 conditions" if group == "sweep-x" else "phi set-point, 4.1w conditions"
        L += [f"**{group}** ({what})", "",
              f"| size ({unit}) | ctrl | rise (s) | overshoot | settle (s) | max {ax} err before dist. | "
              "max swing (rad) | max tension (N) | max tilt (rad) | stable | settled |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(rows, key=lambda r: (SCENARIOS[r["name"]].size, CONTROLLERS.index(r["ctrl"]))):
            m = r["metrics"]
            am = m["axes"][ax]
            L.append(f"| {SCENARIOS[r['name']].size:g} | {LABEL[r['ctrl']]} | {fmt(am['rise'], 3)} | "
                     f"{_overshoot_cell(am)} | {fmt(am['settle'], 3)} | {fmt(am['max_pre'])} | "
                     f"{fmt(m['max_swing'], 3)} | {fmt(m['max_tension'], 3)} | {fmt(m['max_tilt'], 3)} | "
                     f"{_stable_cell(m)} | {fmt(m['settled'])} |")
        L.append("")
        for ctrl in CONTROLLERS:
            if (group, ctrl) in lim:
                ok, bad = lim[(group, ctrl)]
                L.append(f"- {LABEL[ctrl]}: stable up to {fmt(ok)} {unit}" +
                         (f", first unstable at {fmt(bad)} {unit}" if math.isfinite(bad) else " (whole sweep stable)"))
        L.append("")
    return "\n".join(L)
