"""slung_sitl.experiments: a short smoke run (both controllers, files, sane metrics) in the normal suite;
the full chapter-4 set behind ``-m slow``. Sim time only, seeded generators."""
import argparse
import csv
import math

import numpy as np
import pytest

from slung_sitl.experiments import cli, claims, metrics, scenarios, simulate, tables


def _args(tmp_path, *extra):
    p = argparse.ArgumentParser()
    cli.configure(p)
    return p.parse_args(["--out", str(tmp_path), "--quiet", *extra])


def test_min_jerk_and_dip_timing():
    x, v, a = scenarios.min_jerk(1.0, 0.0, 2.0, 0.0, 1.0)
    assert x == pytest.approx(0.5) and v == pytest.approx(15 / 16) and a == pytest.approx(0.0, abs=1e-12)
    assert scenarios.min_jerk(-1, 0, 2, 0, 1) == (0, 0, 0) and scenarios.min_jerk(3, 0, 2, 0, 1)[0] == 1
    # 4.1: the hanging canister's bottom (0.35 m below the CM) meets the surface (-0.40) at t = 10 s
    z10 = scenarios.reference(scenarios.SCENARIOS["4.1-phi0.04"], 10.0)[0][2]
    assert z10 - 0.35 == pytest.approx(-0.40, abs=1e-9)


def test_step_metrics_on_a_known_response():
    t = np.linspace(0, 10, 1001)
    y = 1 - np.exp(-t)                       # first order, tau 1 s
    rise, over, settle = metrics.step_metrics(t, y, 0.0, 1.0)
    assert rise == pytest.approx(math.log(9), abs=0.02)       # 10 -> 90 %: tau ln 9
    assert over == 0.0 and settle == pytest.approx(math.log(20), abs=0.02)


def test_select_groups_and_errors():
    assert {s.name for s in scenarios.select(["4.2"])} == {"4.2-x0.1", "4.2-x0.3", "4.2-x0.4"}
    assert len(scenarios.select(["thesis"])) == 13      # + 4.3-loud, 4.4-fastxy4/16
    assert [s.name for s in scenarios.select(["4.3-ts0.1"])] == ["4.3-ts0.1"]
    with pytest.raises(KeyError):
        scenarios.select(["4.9"])


def test_smoke_run_writes_files_and_both_are_stable(tmp_path, capsys):
    # 4.2 at 0.1 m, 14 s (the wind and current arrive at 12 s), both controllers, one worker
    assert cli.run(_args(tmp_path, "--only", "4.2-x0.1", "--duration", "14")) == 0
    for f in ("fig_4_10.png", "fig_4_11.png", "fig_4_12.png", "metrics.md", "metrics.csv",
              "runs/4.2-x0.1_PID.csv", "runs/4.2-x0.1_ADRC.csv"):
        assert (tmp_path / f).stat().st_size > 100, f
    assert (tmp_path / "claims.md").exists()     # no claim is decidable from one scenario
    assert (tmp_path / "fig_4_12.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*")), "temporary files left behind"
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert {r["controller"] for r in rows} == {"PID", "ADRC"}
    for r in rows:
        assert r["stable"] == "1"
        if r["axis"] == "X":
            assert 0.2 < float(r["rise"]) < 3.0            # 10 -> 90 % of a 0.1 m step
            # the tuned PD-ADRC (slow attitude loop, the rotor lag's margins) overshoots the 0.1 m step
            # of the submerged canister by ~70 % (PID ~25 %), docs/experiments.md
            assert float(r["overshoot"]) < 0.8
            # the step itself, then the current's push (the PD-ADRC's X loop yields ~3 cm)
            assert 0.08 < float(r["max"]) < 0.16
        assert 0.0 <= float(r["rms"]) < 0.1
        assert 0.0 < float(r["max_tension"]) < 20.0 and 0.0 <= float(r["max_swing"]) < 1.2
    run = list(csv.DictReader(open(tmp_path / "runs/4.2-x0.1_PID.csv")))
    assert float(run[0]["t"]) == pytest.approx(0.0) and float(run[-1]["t"]) == pytest.approx(14.0, abs=0.02)
    assert float(run[-1]["x_ref"]) == pytest.approx(0.1)


def test_same_seed_same_numbers():
    scn = scenarios.SCENARIOS["4.3-ts0.005"]
    a = simulate.simulate(scn, "PID", seed=3, duration=1.0)
    b = simulate.simulate(scn, "PID", seed=3, duration=1.0)
    c = simulate.simulate(scn, "PID", seed=4, duration=1.0)
    assert np.array_equal(a["euler"], b["euler"])
    assert not np.array_equal(a["euler"], c["euler"])


def test_claims_decide_on_synthetic_results():
    def res(name, ctrl, iae_pre):
        axes = {ax: {k: 1.0 for k in tables.METRIC_COLS + ("max_pre",)} for ax in metrics.AXES["attitude"]}
        axes["phi"]["iae_pre"] = iae_pre
        return {"name": name, "ctrl": ctrl, "seed": 1,
                "metrics": {"axes": axes, "ditched": False, "stable": True, "reason": ""}}
    rs = [res(f"4.1-phi{p}", c, 1.0 if c == "PID" else 0.5) for p in ("0.04", "0.4") for c in scenarios.CONTROLLERS]
    cl = {c["id"]: c for c in claims.claims(rs)}
    assert cl["4.1a"]["verdict"] == "reproduced"
    assert cl["4.1b"]["verdict"] == "not reproduced"


def _step_result(name, ctrl, *, ditched=False, diverged=False, max_post=0.001):
    axes = {ax: {k: 0.5 for k in tables.METRIC_COLS + ("max_pre",)} for ax in metrics.AXES["step"]}
    for ax in axes:
        axes[ax]["max_post"] = max_post
    return {"name": name, "ctrl": ctrl, "seed": 1,
            "metrics": {"axes": axes, "ditched": ditched, "diverged": diverged,
                        "stable": not (ditched or diverged), "reason": "quad on the water" if ditched else ""}}


def test_a_ditching_pid_is_not_a_control_failure():
    """4.2b "beyond 0.4 m the PID fails": a PID that ditches (legs on the water) does not reproduce it;
    one that diverges where the PD-ADRC is stable does."""
    base = [_step_result(f"4.2-x{x:g}", c) for x in (0.1, 0.3) for c in scenarios.CONTROLLERS]
    ditch = base + [_step_result("4.2-x0.4", "PID", ditched=True), _step_result("4.2-x0.4", "ADRC")]
    div = base + [_step_result("4.2-x0.4", "PID", diverged=True), _step_result("4.2-x0.4", "ADRC")]
    assert {c["id"]: c for c in claims.claims(ditch)}["4.2b"]["verdict"] == "not reproduced"
    assert {c["id"]: c for c in claims.claims(div)}["4.2b"]["verdict"] == "reproduced"


def test_visible_disturbance_contradicts_not_visible():
    calm = [_step_result(f"4.2-x{x:g}", c, max_post=0.001) for x in (0.1, 0.3, 0.4) for c in scenarios.CONTROLLERS]
    pushed = [_step_result(f"4.2-x{x:g}", c, max_post=0.07) for x in (0.1, 0.3, 0.4) for c in scenarios.CONTROLLERS]
    assert {c["id"]: c for c in claims.claims(calm)}["4.2c"]["verdict"] == "reproduced"
    assert {c["id"]: c for c in claims.claims(pushed)}["4.2c"]["verdict"].startswith(("not", "partly"))


def test_docs_claims_are_the_generated_claims():
    """docs/experiments.md carries docs/experiments/claims.md (what the command wrote) verbatim."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    doc = (root / "docs" / "experiments.md").read_text(encoding="utf-8")
    gen = (root / "docs" / "experiments" / "claims.md").read_text(encoding="utf-8")
    block = doc.split(cli.CLAIMS_BEGIN, 1)[1].split(cli.CLAIMS_END, 1)[0]
    assert block.strip() == cli.claims_body(gen).strip()


@pytest.mark.slow
def test_full_set_two_workers(tmp_path):
    """The whole set (all thesis figures, the hold, the sweeps), one seed, two workers: < 10 min."""
    import time

    t0 = time.perf_counter()
    assert cli.run(_args(tmp_path, "--workers", "2")) == 0
    assert time.perf_counter() - t0 < 600
    for n in range(2, 25):
        assert (tmp_path / f"fig_4_{n:02d}.png").exists()
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    stable = {(r["scenario"], r["controller"]): r["stable"] == "1" for r in rows}
    for name in ("4.2-x0.1", "4.2-x0.3", "4.2-x0.4", "4.3-ts0.1", "4.3-ts0.005", "hold-full"):
        assert stable[(name, "PID")] and stable[(name, "ADRC")], name
    text = (tmp_path / "claims.md").read_text()
    for cid in ("4.1a", "4.1b", "4.1c", "4.2a", "4.2b", "4.2c", "4.3a", "4.3b", "4.3c", "4.3d", "4.4",
                "G1", "G2", "G3"):
        assert f"**{cid}**" in text


def test_on_par_in_4_2a_can_fail_on_the_stepped_axis():
    """4.2a's "on par" (IAE within 1.5x, or peaks within 10 % of the step) compares the stepped axis'
    overshoots, not its largest errors (the step itself for both, so that clause always held): X with
    IAE 2x apart and overshoots 5 % vs 60 % is not on par; with overshoots 5 % vs 10 % it is."""
    def res(x, ctrl, iae, over):
        r = _step_result(f"4.2-x{x:g}", ctrl)
        ax = r["metrics"]["axes"]["X"]
        ax["iae"], ax["overshoot"], ax["max"] = iae, over, x      # the largest error: the step, for both
        return r
    for a_over, verdict in ((0.60, "partly reproduced (4/6 comparisons)"), (0.10, "reproduced")):
        rs = [res(x, c, 1.0 if c == "PID" else 2.0, 0.05 if c == "PID" else a_over)
              for x in (0.1, 0.3, 0.4) for c in scenarios.CONTROLLERS]
        assert {c["id"]: c for c in claims.claims(rs)}["4.2a"]["verdict"].startswith(verdict)
