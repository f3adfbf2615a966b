"""Flight report: JSON, Markdown and a PNG figure from a :class:`autopilot.recorder.FlightRecorder`.

Every file is written atomically (temporary file in the same folder, then rename).
"""
from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from mission.fileio import atomic_write_bytes, atomic_write_text


def markdown(summary: dict, title: str = "Flight report") -> str:
    s = summary
    lines = [f"# {title}", ""]
    if "controller" in s:
        lines.append(f"Controller: **{s['controller']}**, seed {s.get('seed', 0)}.")
        lines.append("")
    lines += ["| figure | value |", "|---|---|"]
    for k, label, fmt in (
        ("duration_s", "flight duration", "{:.1f} s"),
        ("sample_volume_ml", "sample volume", "{:.0f} mL"),
        ("fill_time_s", "fill time", "{:.1f} s"),
        ("fill_station_rms_m", "station keeping during fill (RMS error from the sample point)", "{:.3f} m"),
        ("fill_station_max_m", "station keeping during fill (max error from the sample point)", "{:.3f} m"),
        ("fill_station_spread_m", "station keeping during fill (RMS spread about its own mean)", "{:.3f} m"),
        ("max_swing_liftoff_deg", "max swing at lift-off (first 5 s)", "{:.1f} deg"),
        ("max_swing_transit_deg", "max swing in transit", "{:.1f} deg"),
        ("max_swing_after_dip_deg", "max swing after the dip", "{:.1f} deg"),
        ("max_tension_n", "max cable tension", "{:.2f} N"),
        ("max_snatch_tension_n", "max snatch tension (slack -> taut)", "{:.2f} N"),
        ("hard_landings", "hard landings", "{}"),
        ("energy_wh", "energy used", "{:.2f} Wh"),
        ("charge_mah", "charge used", "{:.0f} mAh"),
        ("min_battery_v", "minimum battery voltage", "{:.2f} V"),
        ("final_distance_from_home_m", "landing distance from home", "{:.2f} m"),
        ("landed", "landed", "{}"),
        ("disarmed", "disarmed", "{}"),
        ("canister_on_ground", "canister on the ground", "{}"),
    ):
        if k in s:
            lines.append(f"| {label} | {fmt.format(s[k])} |")
    lines.append(f"| failsafes | {', '.join(f['name'] for f in s.get('failsafes', [])) or 'none'} |")
    if s.get("crash"):
        lines.append(f"| **crash** | **{s['crash']}** |")
    if s.get("touchdowns"):
        lines += ["", "## Touchdowns", "", "| t s | speed m/s | peak leg load N | hard |", "|---|---|---|---|"]
        for td in s["touchdowns"]:
            lines.append(f"| {td['t']:.1f} | {td['speed_mps']:.2f} | {td['peak_load_n']:.0f} | "
                         f"{'yes' if td['hard'] else 'no'} |")
    if s.get("snatches"):
        sn = s["snatches"]
        top = sorted(sn, key=lambda x: -x["peak_n"])[:10]
        lines += ["", "## Cable snatches", "",
                  f"{len(sn)} slack -> taut events, {sum(1 for x in sn if x['above_limit'])} above the warning limit "
                  f"(twice the weight of quad and load); the largest {len(top)}:", "",
                  "| t s | peak N | x the load's dry weight | above the limit |", "|---|---|---|---|"]
        for x in top:
            lines.append(f"| {x['t']:.1f} | {x['peak_n']:.1f} | {x['x_dry_weight']:.1f} | "
                         f"{'yes' if x['above_limit'] else 'no'} |")
    if s.get("samples"):
        lines += ["", "## Samples", "", "| item | target mL | volume mL | outcome |", "|---|---|---|---|"]
        for smp in s["samples"]:
            lines.append(f"| {smp['seq']} | {smp['target_ml']:.0f} | {smp['volume_ml']:.0f} | {smp['outcome']} |")
    if s.get("phases"):
        lines += ["", "## Phases", "", "| start s | phase | duration s |", "|---|---|---|"]
        for p in s["phases"]:
            lines.append(f"| {p['start_s']:.1f} | {p['phase']} | {p['duration_s']:.1f} |")
    return "\n".join(lines) + "\n"


def figure_png(rec, water_polys=(), water_surface=None, title: str = "") -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = rec.arrays()
    t = a["t"]
    fig, ax = plt.subplots(3, 2, figsize=(12, 10))
    m = ax[0, 0]
    for poly in water_polys:
        p = np.array(list(poly) + [poly[0]])
        m.fill(p[:, 0], p[:, 1], color="#9ecae1", alpha=0.6, label="water")
    m.plot(a["x"], a["y"], "k-", lw=1, label="quad")
    m.plot(a["lx"], a["ly"], "C1-", lw=0.8, alpha=0.8, label="canister")
    if t.size:
        m.plot(a["x"][0], a["y"][0], "g^", label="start")
        m.plot(a["x"][-1], a["y"][-1], "rv", label="end")
        pad = 15.0
        m.set_xlim(min(a["x"].min(), a["lx"].min()) - pad, max(a["x"].max(), a["lx"].max()) + pad)
        m.set_ylim(min(a["y"].min(), a["ly"].min()) - pad, max(a["y"].max(), a["ly"].max()) + pad)
    m.set_aspect("equal", adjustable="box")
    m.set_xlabel("east (m)")
    m.set_ylabel("north (m)")
    m.set_title("track")
    m.legend(fontsize=7, loc="best")
    h = ax[0, 1]
    h.plot(t, a["z"], label="quad altitude")
    h.plot(t, a["lz"], label="canister centre")
    if water_surface is not None:
        h.axhline(water_surface, color="C0", ls="--", lw=0.8, label="water surface")
    h.set_ylabel("z (m, ENU)")
    h.legend(fontsize=7)
    ax[1, 0].plot(t, np.where(a["taut"] > 0.5, np.degrees(a["swing"]), np.nan))
    ax[1, 0].set_ylabel("swing angle (deg, cable taut)")
    ax[1, 1].plot(t, a["tension"])
    ax[1, 1].set_ylabel("cable tension (N)")
    ax[2, 0].plot(t, a["fill_ml"])
    ax[2, 0].set_ylabel("fill (mL)")
    ax[2, 1].plot(t, a["batt_v"])
    ax[2, 1].set_ylabel("battery (V)")
    # phase bands on the time plots
    colors = ["#f0f0f0", "#ffffff"]
    for axis in (h, ax[1, 0], ax[1, 1], ax[2, 0], ax[2, 1]):
        for i, (t0, label) in enumerate(rec.phases):
            t1 = rec.phases[i + 1][0] if i + 1 < len(rec.phases) else (t[-1] if t.size else t0)
            axis.axvspan(t0, t1, color=colors[i % 2], zorder=0)
        axis.set_xlabel("t (s)")
        axis.grid(alpha=0.3)
    for i, (t0, label) in enumerate(rec.phases):
        h.text(t0, h.get_ylim()[1], label.split(":")[-1], fontsize=6, rotation=90, va="top")
    fig.suptitle(title or "flight")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def write_report(rec, out_dir: str | Path, summary: dict, stem: str = "flight", water_polys=(),
                 water_surface=None, title: str = "") -> dict[str, Path]:
    """Write ``stem.png``, ``stem.md`` and, last, ``stem.json`` (each atomically): once the JSON exists
    the report is complete."""
    out = Path(out_dir)
    paths = {"json": out / f"{stem}.json", "md": out / f"{stem}.md", "png": out / f"{stem}.png"}
    atomic_write_bytes(paths["png"], figure_png(rec, water_polys, water_surface, title))
    atomic_write_text(paths["md"], markdown(summary, title or "Flight report"))
    atomic_write_text(paths["json"], json.dumps(summary, indent=1, default=float) + "\n")
    return paths
