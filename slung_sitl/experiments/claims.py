"""The thesis' chapter-4 claims (PID vs PD-ADRC), each decided from the metrics: the numbers that
decide it and a verdict (reproduced / partly reproduced (k/n comparisons) / not reproduced), and
``claims.md``.

A claim is decided only when every run it needs is in the results (seed 1; 4.3: means over the seeds
present). Errors in m or rad, IAE in m s or rad s, as in ``metrics``.
"""
from __future__ import annotations

import math

import numpy as np

from slung_sitl.experiments.metrics import sweep_limits
from slung_sitl.experiments.scenarios import CONTROLLERS, LABEL
from slung_sitl.experiments.tables import fmt

ON_PAR = 1.5     # IAE ratio within [1/1.5, 1.5]: "on par"
READINGS_41 = (("4.1", "dip by descent at 10 s"), ("4.1w", "in water from 0 s, current at 10 s"))


def claims(results: list[dict]) -> list[dict]:
    """Each decidable thesis claim as ``{"id", "claim", "verdict", "numbers"}``, in the thesis' order."""
    out: list[dict] = []
    # 4.1, both readings: "4.1" dip by descent, "4.1w" canister in the water from t = 0, current at 10 s
    for pre, reading in READINGS_41:
        if all(_get(results, f"{pre}-phi{p:g}", c) for p in (0.04, 0.4) for c in CONTROLLERS):
            out += _claims_41(results, pre, reading)
    if all(_get(results, f"4.2-x{x:g}", c) for x in (0.1, 0.3, 0.4) for c in CONTROLLERS):
        out += [_claim_42a(results), _claim_42b(results)]
    if all(_get(results, f"4.3-ts{ts:g}", c) for ts in (0.1, 0.005) for c in CONTROLLERS):
        out += _claims_43(results)
    return out


def claims_md(results: list[dict]) -> str:
    """``claims.md``'s body: one bullet per claim with its verdict, the numbers below it."""
    L = []
    for c in claims(results):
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
            # on par: IAE within a factor 1.5, or peak errors differing by < 10 % of the step (the
            # difference is then invisible at the scale of the thesis' plots)
            par.append(1 / ON_PAR <= rr <= ON_PAR or abs(P["axes"][ax]["max"] - A["axes"][ax]["max"]) < 0.1 * x)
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


def _claim_42b(results) -> dict:
    P, A = _pair(results, "4.2-x0.4")
    lim = sweep_limits(results)
    nums = [f"x 0.4: PID stable {fmt(P['stable'])}, ADRC stable {fmt(A['stable'])}; max |X error| PID "
            f"{P['axes']['X']['max']:.3g} / ADRC {A['axes']['X']['max']:.3g} m, overshoot "
            f"{P['axes']['X']['overshoot'] * 100:.1f} / {A['axes']['X']['overshoot'] * 100:.1f} %, osc. RMS "
            f"{P['axes']['X']['hf_rms']:.3g} / {A['axes']['X']['hf_rms']:.3g} m"]
    okp = (not P["stable"]) and A["stable"]
    if ("sweep-x", "PID") in lim and ("sweep-x", "ADRC") in lim:
        lp, la = lim[("sweep-x", "PID")], lim[("sweep-x", "ADRC")]
        nums.append(f"X-step sweep: PID stable up to {fmt(lp[0])} m (first unstable {fmt(lp[1])}), "
                    f"ADRC up to {fmt(la[0])} m (first unstable {fmt(la[1])})")
        pl = lp[1] if math.isfinite(lp[1]) else math.inf
        al = la[1] if math.isfinite(la[1]) else math.inf
        okp = okp or (pl <= 0.6 and al > pl)
    return _claim("4.2b", "beyond 0.4 m the PID fails while the PD-ADRC still balances (large oscillations)",
                  "reproduced" if okp else "not reproduced", nums)


# ---- 4.3: trajectory with noise (means over the seeds; "noise-induced" = noisy minus noise-free run) --
def _claims_43(results) -> list[dict]:
    def row(ts, ax):
        def g(c, k):
            return _mean_over_seeds(results, f"4.3-ts{ts:g}", c, ax, k)
        return {k: (g("PID", k), g("ADRC", k)) for k in ("iae", "hf_rms", "noise_rms", "max")}
    nums = {0.1: [], 0.005: []}
    par, worse = [], []
    for ts in (0.1, 0.005):
        for ax in ("X", "Y", "Z"):
            v = row(ts, ax)
            (p, a), (ph, ah), (pn, an) = v["iae"], v["hf_rms"], v["noise_rms"]
            key = (pn, an) if math.isfinite(pn) and math.isfinite(an) else (ph, ah)
            if ts == 0.1:
                par.append(1 / ON_PAR <= _ratio(*key) <= ON_PAR)
            else:
                worse.append(_ratio(*key) > 1.2)
            nums[ts].append(f"Ts {ts:g}, {ax}: noise-induced RMS PID {pn * 1000:.3g} vs ADRC {an * 1000:.3g} mm "
                            f"(PID/ADRC {_ratio(pn, an):.2f}); IAE PID {p:.3g} vs ADRC {a:.3g} m s "
                            f"(PID/ADRC {_ratio(p, a):.2f}); osc. RMS PID {ph * 1000:.3g} vs ADRC {ah * 1000:.3g} mm")
    return [_claim("4.3a", "at noise sample time 0.1 s both have almost the same performance", _verdict(par),
                   nums[0.1]),
            _claim("4.3b", "at 0.005 s the PID is noticeably worse (small oscillations the PD-ADRC does not show)",
                   _verdict(worse), nums[0.005])]
