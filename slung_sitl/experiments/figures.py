"""Every figure of the experiments (matplotlib, Agg, PNG written atomically): the thesis' figures
4.2-4.24 (PID against PD-ADRC on one axis of one scenario), the second reading of 4.1 (``fig_4_NNw``),
the 60 s hold and both sweeps.

Axes in the thesis' units: phi, theta, psi in rad, X, Y, Z in m (ENU world), t in s of sim time.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from mission.fileio import atomic_write_bytes
from slung_sitl.experiments.metrics import axis_signal
from slung_sitl.experiments.scenarios import CONTROLLERS, LABEL, SCENARIOS

COLOR = {"PID": "tab:red", "ADRC": "tab:blue"}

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
HOLDS = ("hold-full", "hold-empty")
# the runs whose recorded arrays (seed 1) some figure draws
PLOTTED = {f[1] for f in FIGURES} | {f[2] for f in FIGURES_W} | set(HOLDS)
PLOT_KEYS = ("t", "pos", "euler", "ref_pos", "ref_att", "cable_angle", "tension",   # the arrays they draw
             "_ditched", "_diverged", "_reason")                                  # and the run's fate

UNIT = {"phi": "rad", "theta": "rad", "psi": "rad", "X": "m", "Y": "m", "Z": "m"}
FRAME = {"phi": "", "theta": "", "psi": "", "X": " in E-frame", "Y": " in E-frame", "Z": " in E-frame"}
DIST_LABEL = {"4.1": "canister dipped", "4.1w": "current on", "4.2": "wind + current on", "4.3": "descent (dip)"}


def write_figures(results: list[dict], dest: Path) -> None:
    """Every figure the runs in ``results`` allow (thesis figures need both arrays of a scenario's
    seed-1 runs or one of them; sweeps their metrics) into folder ``dest``."""
    recs = {(r["name"], r["ctrl"]): r["rec"] for r in results if "rec" in r}
    for num, name, axis, title in FIGURES:
        pair = {c: recs[(name, c)] for c in CONTROLLERS if (name, c) in recs}
        if pair:
            plot_figure(num, name, axis, title, pair, dest / f"fig_4_{num:02d}.png")
    for label, num, name, axis, title in FIGURES_W:
        pair = {c: recs[(name, c)] for c in CONTROLLERS if (name, c) in recs}
        if pair:
            plot_figure(label, name, axis, title, pair, dest / f"fig_4_{num:02d}w.png")
    if any(k[0].startswith("hold") for k in recs):
        plot_hold(recs, dest / "fig_hold.png")
    for g in ("sweep-x", "sweep-phi"):
        if any(SCENARIOS[r["name"]].group == g for r in results):
            plot_sweep(results, g, dest / f"fig_{g.replace('-', '_')}.png")


def _plt():
    # matplotlib is imported on first use, not at the top: it is heavy (~0.6 s) and only the figures
    # need it (the command line and the runs in the worker processes do not).
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_fig(fig, path: Path, dpi: int = 80) -> None:
    """PNG written atomically (temp file in the same folder, then renamed)."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    atomic_write_bytes(Path(path), buf.getvalue())


def plot_figure(num, scn_name, axis, title, recs: dict, path: Path) -> None:
    """One axis of one scenario, each controller in ``recs`` ({ctrl: arrays}) and the set-point;
    ``num``: the thesis figure number (int) or a label such as "4.2w"."""
    plt = _plt()
    scn = SCENARIOS[scn_name]
    fig, ax = plt.subplots(figsize=(6.0, 3.3))
    ref_drawn = False
    notes = []
    for ctrl in CONTROLLERS:
        rec = recs.get(ctrl)
        if rec is None:
            continue
        y, r = axis_signal(rec, axis)
        if rec.get("_ditched") or rec.get("_diverged"):
            # a run that ditched or diverged is flagged, not drawn as data
            notes.append(f"{LABEL[ctrl]}: {rec.get('_reason', 'stopped')} (not plotted)")
        else:
            ax.plot(rec["t"], y, color=COLOR[ctrl], lw=1.1, label=LABEL[ctrl])
        if not ref_drawn and np.any(np.isfinite(r)):
            ax.plot(rec["t"], r, "k--", lw=0.8, label="set-point")
            ref_drawn = True
    if scn.t_dist > 0:
        ax.axvline(scn.t_dist, color="0.5", lw=0.7, ls=":")
        ax.text(scn.t_dist, ax.get_ylim()[1], " " + DIST_LABEL.get(scn.group, ""), fontsize=7, va="top",
                color="0.35")
    for i, note in enumerate(notes):
        ax.text(0.02, 0.06 + 0.09 * i, note, transform=ax.transAxes, fontsize=7, color="tab:red")
    ax.set_title(f"Fig. 4.{num}: {title}" if isinstance(num, int) else f"Fig. {num}: {title}", fontsize=10)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{axis}{FRAME[axis]} ({UNIT[axis]})")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    save_fig(fig, path)
    plt.close(fig)


def plot_hold(recs: dict, path: Path) -> None:
    """Horizontal error (cm) of both holds, full and empty canister; ``recs``: {(name, ctrl): arrays}."""
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(8.0, 3.0), sharey=True)
    for k, name in enumerate(HOLDS):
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
    """Peak error before the disturbance relative to the set-point against its size, unstable runs
    crossed; ``rows``: the results (seed 1 used)."""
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
