"""The thesis' chapter-4 claims (PID vs PD-ADRC), each decided from the metrics: the numbers that
decide it and a verdict (reproduced / partly reproduced (k/n comparisons) / not reproduced), and
``claims.md``; then the goals beyond the thesis, decided from the robustness matrix
(:mod:`slung_sitl.experiments.matrix`).

A claim is decided only when every run it needs is in the results. The noise-free scenarios are
deterministic (one run each: a difference there is exact, no test needed); the noisy 4.3 scenarios
are compared over the seeds with a paired Wilcoxon signed-rank test (seed k of one controller against
seed k of the other: the same noise draws), and "worse"/"better" needs p < 0.05. A run that ditched
(the quad's legs on the water: a geometry/thrust limit) is not counted as a control failure; one that
diverged is. Errors in m or rad, IAE in m s or rad s, as in ``metrics``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from slung_sitl.experiments.matrix import summarise
from slung_sitl.experiments.metrics import sweep_limits
from slung_sitl.experiments.scenarios import CONTROLLERS, LABEL, SCENARIOS
from slung_sitl.experiments.tables import fmt

ON_PAR = 1.5     # IAE ratio within [1/1.5, 1.5]: "on par"
READINGS_41 = (("4.1", "dip by descent at 10 s"), ("4.1w", "in water from 0 s, current at 10 s"))


ALPHA = 0.05          # significance level of every paired test
VISIBLE = 0.10        # 4.2: a disturbance is visible on the thesis' plots above 10 % of the step


def claims(results: list[dict], matrix: list[dict] | None = None) -> list[dict]:
    """Each decidable claim as ``{"id", "claim", "verdict", "numbers"}``, in the thesis' order, then
    the goals beyond it (from ``matrix``'s runs)."""
    out: list[dict] = []
    # 4.1, both readings: "4.1" dip by descent, "4.1w" canister in the water from t = 0, current at 10 s
    for pre, reading in READINGS_41:
        if all(_get(results, f"{pre}-phi{p:g}", c) for p in (0.04, 0.4) for c in CONTROLLERS):
            out += _claims_41(results, pre, reading)
    if all(_get(results, f"4.2-x{x:g}", c) for x in (0.1, 0.3, 0.4) for c in CONTROLLERS):
        out += [_claim_42a(results), _claim_42b(results), _claim_42c(results)]
    if all(_get(results, f"4.3-ts{ts:g}", c) for ts in (0.1, 0.005) for c in CONTROLLERS):
        out += _claims_43(results)
        if all(_get(results, "4.3-clean", c) for c in CONTROLLERS):
            out.append(_claim_43c(results))
        if all(_get(results, "4.3-loud", c) for c in CONTROLLERS):
            out.append(_claim_43d(results))
    if all(_get(results, f"4.4-fastxy{k:g}", c) for k in (4, 16) for c in CONTROLLERS) and \
            all(_get(results, "4.2-x0.4", c) for c in CONTROLLERS):
        out.append(_claim_44(results))
    if matrix:
        out += _claims_matrix(matrix)
    return out


def claims_md(results: list[dict], matrix: list[dict] | None = None) -> str:
    """``claims.md``'s body: one bullet per claim with its verdict, the numbers below it."""
    L = []
    for c in claims(results, matrix):
        L.append(f"- **{c['id']}** — *{c['claim']}*: **{c['verdict']}**")
        L += [f"  - {n}" for n in c["numbers"]]
    return "\n".join(L) + "\n"


def _claim(cid: str, claim: str, verdict: str, numbers: list[str]) -> dict:
    return {"id": cid, "claim": claim, "verdict": verdict, "numbers": numbers}


def _verdict(flags: list[bool]) -> str:
    if flags and all(flags):
        return "reproduced"
    if any(flags):
        return f"partly reproduced ({sum(flags)}/{len(flags)} comparisons)"
    return "not reproduced"


def _ratio(a, b):
    return a / b if b > 0 else math.inf


def _get(results, name, ctrl, seed=1):
    """The metrics of one run, or None."""
    for r in results:
        if r["name"] == name and r["ctrl"] == ctrl and r["seed"] == seed:
            return r["metrics"]
    return None


def _mean_over_seeds(results, name, ctrl, ax, key):
    v = [r["metrics"]["axes"][ax][key] for r in results if r["name"] == name and r["ctrl"] == ctrl]
    v = [x for x in v if math.isfinite(x)]
    return float(np.mean(v)) if v else math.nan


def _pair(results, name):
    """(PID metrics, ADRC metrics) of a scenario, seed 1."""
    return _get(results, name, "PID"), _get(results, name, "ADRC")


# ---- 4.1: attitude set-point, then the dip / the current ---------------------------------------------
def _claims_41(results, pre: str, reading: str) -> list[dict]:
    nums, better = [], []
    for p in (0.04, 0.4):
        P, A = _pair(results, f"{pre}-phi{p:g}")
        a, b = A["axes"]["phi"], P["axes"]["phi"]
        better.append(a["iae_pre"] < b["iae_pre"])
        nums.append(f"phi {p:g}: IAE 0-10 s ADRC {a['iae_pre']:.4g} vs PID {b['iae_pre']:.4g} rad s; "
                    f"rise {fmt(a['rise'], 3)} vs {fmt(b['rise'], 3)} s, overshoot {a['overshoot'] * 100:.1f} vs "
                    f"{b['overshoot'] * 100:.1f} %, settle {fmt(a['settle'], 3)} vs {fmt(b['settle'], 3)} s")
    out = [_claim(f"{pre}a", f"PD-ADRC follows the desired phi better [{reading}]", _verdict(better), nums)]
    nums, weaker = [], []
    for p in (0.04, 0.4):
        P, A = _pair(results, f"{pre}-phi{p:g}")
        for ax in ("theta", "psi"):
            weaker.append(A["axes"][ax]["iae_pre"] > P["axes"][ax]["iae_pre"])
            nums.append(f"phi {p:g}, {ax}: IAE 0-10 s ADRC {A['axes'][ax]['iae_pre']:.3g} vs PID "
                        f"{P['axes'][ax]['iae_pre']:.3g} rad s (max {A['axes'][ax]['max_pre']:.3g} vs "
                        f"{P['axes'][ax]['max_pre']:.3g} rad)")
    out.append(_claim(f"{pre}b", f"PD-ADRC is somewhat weaker at holding theta = psi = 0 [{reading}]",
                      _verdict(weaker), nums))
    nums, ok = [], []
    for p in (0.04, 0.4):
        P, A = _pair(results, f"{pre}-phi{p:g}")
        if A["ditched"] or P["ditched"]:
            nums.append(f"phi {p:g}: " + "; ".join(f"{LABEL[c]} {m['reason']}" for c, m in
                                                    (("PID", P), ("ADRC", A)) if m["ditched"]))
        for ax in ("phi", "theta", "Z", "psi"):
            a, b = A["axes"][ax]["iae_post"], P["axes"][ax]["iae_post"]
            want = a > b if ax == "psi" else a < b
            ok.append(want and not A["ditched"] and not P["ditched"])
            nums.append(f"phi {p:g}, {ax}: IAE after 10 s ADRC {a:.3g} vs PID {b:.3g} "
                        f"(max {A['axes'][ax]['max_post']:.3g} vs {P['axes'][ax]['max_post']:.3g})")
    out.append(_claim(f"{pre}c", f"PD-ADRC rejects the water current better on every coordinate except psi "
                                 f"[{reading}]", _verdict(ok), nums))
    return out


# ---- 4.2: spatial step, then wind and current ------------------------------------------------------
def _claim_42a(results) -> dict:
    nums, par, detail = [], [], []
    for x in (0.1, 0.3):
        P, A = _pair(results, f"4.2-x{x:g}")
        for ax in ("X", "Y", "Z"):
            rr = _ratio(P["axes"][ax]["iae"], A["axes"][ax]["iae"])
            # on par: IAE within a factor 1.5, or the peaks differing by < 10 % of the step (the
            # difference is then invisible at the scale of the thesis' plots). The peak of the stepped
            # axis is its overshoot (its largest error is the step itself, at the start, for both);
            # of the others, the largest error
            par.append(1 / ON_PAR <= rr <= ON_PAR or _peaks_close(P["axes"][ax], A["axes"][ax], x, ax == "X"))
            detail.append((ax == "X") == (rr > 1.0))
            nums.append(f"x {x:g}, {ax}: IAE PID {P['axes'][ax]['iae']:.3g} vs ADRC {A['axes'][ax]['iae']:.3g} m s "
                        f"(PID/ADRC {rr:.2f}; max {P['axes'][ax]['max']:.3g} vs {A['axes'][ax]['max']:.3g} m)")
        px, ax_ = P["axes"]["X"], A["axes"]["X"]
        nums.append(f"x {x:g}, X step: rise PID {fmt(px['rise'], 3)} / ADRC {fmt(ax_['rise'], 3)} s, overshoot "
                    f"{px['overshoot'] * 100:.1f} / {ax_['overshoot'] * 100:.1f} %, settle {fmt(px['settle'], 3)} / "
                    f"{fmt(ax_['settle'], 3)} s")
    return _claim("4.2a", "at 0.1 and 0.3 m both are on par (PID worse in X, better in Y and Z)",
                  _verdict(par) + ("" if all(detail) else "; the finer X-worse/Y,Z-better ranking: "
                                   + _verdict(detail)), nums)


def _peaks_close(P: dict, A: dict, step: float, stepped: bool) -> bool:
    """The two axes' peaks (metrics ``P``, ``A``) within VISIBLE of the ``step`` (m): the overshoots of the
    stepped axis (its largest error is the step itself, for both), the largest errors of the others."""
    if stepped:
        a, b = P["overshoot"], A["overshoot"]
        return bool(math.isfinite(a) and math.isfinite(b) and abs(a - b) < VISIBLE)
    return bool(abs(P["max"] - A["max"]) < VISIBLE * step)


def _claim_42b(results) -> dict:
    """PID fails beyond 0.4 m: a *control* failure (divergence) of the PID where the PD-ADRC is stable;
    a ditching (legs on the water) is a geometry/thrust limit and does not count."""
    P, A = _pair(results, "4.2-x0.4")
    nums = [f"x 0.4: PID {_fate(P)}, ADRC {_fate(A)}; max |X error| PID {P['axes']['X']['max']:.3g} / ADRC "
            f"{A['axes']['X']['max']:.3g} m, overshoot {P['axes']['X']['overshoot'] * 100:.1f} / "
            f"{A['axes']['X']['overshoot'] * 100:.1f} %, osc. RMS {P['axes']['X']['hf_rms']:.3g} / "
            f"{A['axes']['X']['hf_rms']:.3g} m"]
    ok = P["diverged"] and A["stable"]
    sweep = sorted((SCENARIOS[r["name"]].size, r["ctrl"], r["metrics"]) for r in results
                   if SCENARIOS[r["name"]].group == "sweep-x" and r["seed"] == 1)
    if sweep:
        lim = sweep_limits(results)
        for c in CONTROLLERS:
            if ("sweep-x", c) in lim:
                last, first = lim[("sweep-x", c)]
                m = next((mm for sz, cc, mm in sweep if cc == c and sz == first), None)
                why = f" ({_fate(m)})" if m else ""
                nums.append(f"X-step sweep: {LABEL[c]} stable up to {fmt(last)} m, first unstable at {fmt(first)} m{why}")
        # a control failure of the PID within the thesis' range (<= 0.6 m) where the ADRC is stable
        for sz, c, m in sweep:
            if c == "PID" and 0.4 <= sz <= 0.6 and m["diverged"]:
                a = next((mm for s2, c2, mm in sweep if c2 == "ADRC" and s2 == sz), None)
                ok = ok or bool(a and a["stable"])
    return _claim("4.2b", "beyond 0.4 m the PID fails while the PD-ADRC still balances (large oscillations)",
                  "reproduced" if ok else "not reproduced", nums)


def _fate(m) -> str:
    if m is None:
        return "not run"
    if m["ditched"]:
        return f"ditched ({m['reason']}: legs on the water, not a loss of control)"
    if m["diverged"] or not m["stable"]:
        return f"unstable ({m['reason']})"
    return "stable"


def _claim_42c(results) -> dict:
    """The wind and current (from 12 s) are not visible on the plots: the error they cause after the
    onset stays below VISIBLE of the step on every axis."""
    nums, flags = [], []
    for x in (0.1, 0.3, 0.4):
        for c in CONTROLLERS:
            m = _get(results, f"4.2-x{x:g}", c)
            for ax in ("X", "Y", "Z"):
                post = m["axes"][ax]["max_post"]
                # X: the error after the onset around the settled step; Y, Z: held at 0
                flags.append(post < VISIBLE * x)
                nums.append(f"x {x:g}, {LABEL[c]}, {ax}: max error after the onset {post * 100:.2f} cm "
                            f"({post / x * 100:.0f} % of the step)")
    return _claim("4.2c", "the effect of the wind gust and the water current is not visible in the graphs",
                  _verdict(flags), nums)


# ---- 4.3: trajectory with noise (per seed; "noise-induced" = noisy minus noise-free run) ------------
def _per_seed(results, name, ctrl, ax, key) -> dict:
    return {r["seed"]: r["metrics"]["axes"][ax][key] for r in results
            if r["name"] == name and r["ctrl"] == ctrl and math.isfinite(r["metrics"]["axes"][ax][key])}


def _paired_p(a: dict, b: dict) -> tuple[float, int]:
    """(two-sided Wilcoxon signed-rank p of a - b over the common seeds, n)."""
    common = sorted(set(a) & set(b))
    d = np.array([a[s] - b[s] for s in common])
    if len(d) < 2 or not np.any(d != 0):
        return math.nan, len(d)
    return float(stats.wilcoxon(d).pvalue), len(d)


def _independent_p(a: dict, b: dict) -> float:
    """Two-sided Mann-Whitney U p of two independent samples (different noise realisations)."""
    x, y = list(a.values()), list(b.values())
    if len(x) < 2 or len(y) < 2:
        return math.nan
    return float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)


def _claims_43(results) -> list[dict]:
    nums = {0.1: [], 0.005: []}
    par, worse = [], []
    for ts in (0.1, 0.005):
        name = f"4.3-ts{ts:g}"
        for ax in ("X", "Y", "Z"):
            iae = {c: _per_seed(results, name, c, ax, "iae") for c in CONTROLLERS}
            nz = {c: _per_seed(results, name, c, ax, "noise_rms") for c in CONTROLLERS}
            mi = {c: float(np.mean(list(v.values()))) if v else math.nan for c, v in iae.items()}
            mn = {c: float(np.mean(list(v.values()))) if v else math.nan for c, v in nz.items()}
            p_nz, n = _paired_p(nz["PID"], nz["ADRC"])
            if ts == 0.1:
                # "almost the same performance": what the plots show, the tracking error
                par.append(1 / ON_PAR <= _ratio(mi["PID"], mi["ADRC"]) <= ON_PAR)
            else:
                # "noticeably worse": the PID's tracking error visibly (x1.2) and significantly larger,
                # and the noise it lets through larger than at 0.1 s (the claim is about lowering Ts)
                p_iae, _ = _paired_p(iae["PID"], iae["ADRC"])
                base = _per_seed(results, "4.3-ts0.1", "PID", ax, "noise_rms")
                p_ts = _independent_p(nz["PID"], base)
                more = (np.isfinite(p_ts) and p_ts < ALPHA and np.mean(list(nz["PID"].values()))
                        > np.mean(list(base.values())))
                worse.append(bool(_ratio(mi["PID"], mi["ADRC"]) > 1.2 and np.isfinite(p_iae) and p_iae < ALPHA
                                  and more))
                nums[ts].append(f"Ts 0.005, {ax}: PID noise-induced RMS {mn['PID'] * 1000:.3g} mm here vs "
                                f"{np.mean(list(base.values())) * 1000:.3g} mm at Ts 0.1 (Mann-Whitney p {p_ts:.3g})")
            nums[ts].append(f"Ts {ts:g}, {ax}: IAE PID {mi['PID']:.4g} vs ADRC {mi['ADRC']:.4g} m s "
                            f"(PID/ADRC {_ratio(mi['PID'], mi['ADRC']):.3f}); noise-induced RMS PID "
                            f"{mn['PID'] * 1000:.3g} vs ADRC {mn['ADRC'] * 1000:.3g} mm (PID/ADRC "
                            f"{_ratio(mn['PID'], mn['ADRC']):.2f}, paired Wilcoxon p {p_nz:.3g}, n {n})")
    return [_claim("4.3a", "at noise sample time 0.1 s both have almost the same performance", _verdict(par),
                   nums[0.1]),
            _claim("4.3b", "at 0.005 s the PID is noticeably worse (small oscillations the PD-ADRC does not show)",
                   _verdict(worse), nums[0.005])]


def _claim_43c(results) -> dict:
    """The current (acting on the dipped canister after the 10-16 s descent) does not tell them apart:
    the horizontal error after 10 s of the noise-free run is on par."""
    P, A = _pair(results, "4.3-clean")
    nums, flags = [], []
    for ax in ("X", "Y"):
        a, b = P["axes"][ax]["iae_post"], A["axes"][ax]["iae_post"]
        flags.append(1 / ON_PAR <= _ratio(a, b) <= ON_PAR)
        nums.append(f"{ax} after 10 s (dip and current, no noise): IAE PID {a:.4g} vs ADRC {b:.4g} m s "
                    f"(PID/ADRC {_ratio(a, b):.2f}); max {P['axes'][ax]['max_post'] * 100:.2f} vs "
                    f"{A['axes'][ax]['max_post'] * 100:.2f} cm")
    return _claim("4.3c", "the water current is not a fast or strong enough disturbance to tell the controllers apart",
                  _verdict(flags), nums)


def _claim_43d(results) -> dict:
    """More noise power (100x at Ts 0.005) favours the PD-ADRC further: its advantage (PID/ADRC of the
    noise-induced RMS) grows from 0.005 s at the thesis' power, on every axis, and it stays better."""
    nums, flags = [], []
    for ax in ("X", "Y", "Z"):
        r0 = {c: _per_seed(results, "4.3-ts0.005", c, ax, "noise_rms") for c in CONTROLLERS}
        r1 = {c: _per_seed(results, "4.3-loud", c, ax, "noise_rms") for c in CONTROLLERS}
        m0 = {c: float(np.mean(list(v.values()))) if v else math.nan for c, v in r0.items()}
        m1 = {c: float(np.mean(list(v.values()))) if v else math.nan for c, v in r1.items()}
        q0, q1 = _ratio(m0["PID"], m0["ADRC"]), _ratio(m1["PID"], m1["ADRC"])
        p1, n = _paired_p(r1["PID"], r1["ADRC"])
        better = q1 > 1.0 and np.isfinite(p1) and p1 < ALPHA
        flags.append(bool(better and q1 > q0))
        nums.append(f"{ax}: PID/ADRC of the noise-induced RMS {q0:.2f} (power 0.005) -> {q1:.2f} (power 0.5); "
                    f"at 0.5 PID {m1['PID'] * 1000:.3g} vs ADRC {m1['ADRC'] * 1000:.3g} mm (paired p {p1:.3g}, n {n})")
    return _claim("4.3d", "lowering the sample time or raising the noise power further favours the PD-ADRC",
                  _verdict(flags), nums)


def _claim_44(results) -> dict:
    """Too fast PIDx/PIDy "can result in a faulty behaviour": with the position loops 4x / 16x faster in
    P (D 2x / 4x) on 4.2's 0.4 m step. Destabilised = diverged (a ditching is not counted as such);
    faulty = the X oscillation RMS 3x or the overshoot 2x the nominal gains', or a ditching."""
    nums, unstable, faulty = [], [], []
    for c in CONTROLLERS:
        base = _get(results, "4.2-x0.4", c)
        for k in (4, 16):
            m = _get(results, f"4.4-fastxy{k:g}", c)
            div = bool(m["diverged"] or (not m["stable"] and not m["ditched"]))
            hf, hf0 = m["axes"]["X"]["hf_rms"], base["axes"]["X"]["hf_rms"]
            ov, ov0 = m["axes"]["X"]["overshoot"], base["axes"]["X"]["overshoot"]
            unstable.append(div)
            faulty.append(div or m["ditched"] or (math.isfinite(hf) and hf > 3 * hf0)
                          or (math.isfinite(ov) and ov > 2 * ov0))
            nums.append(f"{LABEL[c]}, position loops x{k:g}: {_fate(m)}; X osc. RMS {hf * 1000:.3g} "
                        f"vs {hf0 * 1000:.3g} mm nominal, overshoot {ov * 100:.1f} vs {ov0 * 100:.1f} %, "
                        f"max swing {m['max_swing']:.2f} vs {base['max_swing']:.2f} rad")
    if any(unstable):
        verdict = "reproduced (destabilised: " + _verdict(unstable) + ")"
    elif any(faulty):
        verdict = "partly reproduced: faulty (large oscillations, overshoot or ditching) but not unstable, " + \
                  f"{sum(faulty)}/{len(faulty)} comparisons"
    else:
        verdict = "not reproduced"
    return _claim("4.4", "too fast PIDx/PIDy destabilise the system (faulty behaviour)", verdict, nums)


# ---- beyond the thesis: the goals, from the robustness matrix -------------------------------------
def _claims_matrix(matrix: list[dict]) -> list[dict]:
    s = summarise(matrix)
    cells, out = s["cells"], []
    ctrls = sorted({k for _, k in cells}, key=lambda n: ["PID", "ADRC", "LQR"].index(n) if n in
                   ("PID", "ADRC", "LQR") else 9)
    if any(c == "latency 10 ms" for c, _ in cells):
        flags, nums = [], []
        for k in ctrls:
            v = cells.get(("latency 10 ms", k))
            if v:
                flags.append(v["stable"] == v["n"])
                nums.append(f"{k}: stable in {v['stable']}/{v['n']} runs at 10 ms (20 ms: "
                            f"{cells.get(('latency 20 ms', k), {}).get('stable', '-')}/"
                            f"{cells.get(('latency 20 ms', k), {}).get('n', '-')})")
        out.append(_claim("G1", "every controller is stable at 10 ms latency (matrix, every seed)", _verdict(flags), nums))
    if any(c == "dipped" for c, _ in cells):
        nums, best = [], (math.inf, "")
        win = next((r.get("window", "") for r in matrix if r["cell"] == "dipped"), "")
        over = f" over {win} (settled)" if win else " over the whole run"
        for k in ctrls:
            v = cells.get(("dipped", k))
            if v:
                m, lo, hi = v["h_rms"]
                starts = [r["h_rms_start"] for r in matrix if r["cell"] == "dipped" and r["ctrl"] == k
                          and r["stable"] and math.isfinite(r.get("h_rms_start", math.nan))]
                start = (f"; the start-up transient (first 10 s after the start at the trim) "
                         f"{np.mean(starts) * 100:.2f} cm" if starts and win else "")
                nums.append(f"{k}: horizontal RMS{over} {m * 100:.2f} cm [95 % CI {lo * 100:.2f}, {hi * 100:.2f}], "
                            f"stable {v['stable']}/{v['n']}{start}")
                if v["stable"] == v["n"] and np.isfinite(hi) and hi < best[0]:
                    best = (hi, k)
        out.append(_claim("G2", "station keeping over the sample point, canister dipped in the 0.7 m/s current: "
                                "horizontal RMS <= 5 cm once settled (best controller, upper 95 % bound)",
                          "reproduced" if best[0] <= 0.05 else "not reproduced",
                          nums + [f"best: {best[1] or '-'} (upper bound {best[0] * 100:.2f} cm)"]))
    if any(c == "full canister" for c, _ in cells):
        nums, best = [], (math.inf, "")
        for cell in ("nominal", "full canister", "full, anti-swing", "full, ZV shaper", "full, ZVD shaper"):
            for k in ctrls:
                v = cells.get((cell, k))
                if v:
                    m, lo, hi = v["swing_late"]
                    nums.append(f"{cell}, {k}: swing 3 s after the transit {math.degrees(m):.1f} deg "
                                f"[{math.degrees(lo):.1f}, {math.degrees(hi):.1f}], stable {v['stable']}/{v['n']}")
                    if v["stable"] == v["n"] and np.isfinite(hi) and hi < best[0]:
                        best = (hi, f"{k} ({cell})")
        out.append(_claim("G3", "swing <= 10 deg within 3 s after a transit (best controller and option, upper "
                                "95 % bound)", "reproduced" if best[0] <= math.radians(10) else "not reproduced",
                          nums + [f"best: {best[1] or '-'} ({math.degrees(best[0]):.1f} deg)"]))
        pairs, nums = s["pairs"], []
        for (c, a, b, m), q in pairs.items():
            if m == "swing_late" and q["better"] and c != "dipped":     # (dipped: no transit)
                nums.append(f"{c}: {a if q['better'] == 'a' else b} swings less than {b if q['better'] == 'a' else a} "
                            f"(difference {math.degrees(q['diff']):+.1f} deg [{math.degrees(q['lo']):+.1f}, "
                            f"{math.degrees(q['hi']):+.1f}], Wilcoxon p {q['p']:.3f})")
        if nums:
            out.append(_claim("G4", "significant differences in the swing after the transit (paired over seeds)",
                              "measured", nums))
    return out
