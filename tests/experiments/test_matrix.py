"""The robustness matrix's statistics (confidence intervals, paired tests) and one of its runs."""
import math

import numpy as np
import pytest

from slung_sitl.experiments import matrix as X
from slung_sitl.experiments import claims


def test_mean_ci_of_known_data():
    m, lo, hi = X.mean_ci([1.0, 2.0, 3.0, 4.0])
    assert m == 2.5
    assert (hi - m) == pytest.approx(3.182446 * np.std([1, 2, 3, 4], ddof=1) / 2, rel=1e-5)   # t(0.975, 3)
    assert math.isnan(X.mean_ci([])[0])


def _runs(vals, ctrl, stable=True):
    return {i + 1: {"seed": i + 1, "ctrl": ctrl, "stable": stable, "h_rms": v} for i, v in enumerate(vals)}


def test_paired_test_finds_a_consistent_difference_and_not_noise():
    rng = np.random.default_rng(0)
    base = rng.uniform(0.02, 0.08, 10)
    q = X.paired(_runs(base, "A"), _runs(base + 0.01 + rng.normal(0, 0.001, 10), "B"), "h_rms")
    assert q["better"] == "a" and q["p"] < 0.01 and q["hi"] < 0
    q = X.paired(_runs(base, "A"), _runs(base + rng.normal(0, 0.01, 10), "B"), "h_rms")
    assert q["better"] == "" or q["p"] < 0.05


def test_unstable_runs_are_left_out_of_the_pairs():
    q = X.paired(_runs([0.1, 0.2, 0.3], "A"), _runs([0.1, 0.2, 0.3], "B", stable=False), "h_rms")
    assert q["n"] == 0 and q["better"] == ""


def test_same_seed_same_draws_for_every_controller():
    assert X.draws(3) == X.draws(3) and X.draws(3) != X.draws(4)


def test_zv_shaper_has_the_half_period_and_unit_gain():
    from physics import PlantParams
    p = PlantParams.from_seed()
    sh = X.shaper("zv", p)
    assert sum(a for _, a in sh) == pytest.approx(1.0)
    assert sh[1][0] == pytest.approx(math.pi * math.sqrt((p.cable_length + p.cable_r_pen) / p.vehicle_gravity))
    assert sum(a for _, a in X.shaper("zvd", p)) == pytest.approx(1.0)


def test_one_nominal_run_is_stable_and_reports_its_metrics():
    r = X.fly(X.CELLS[0], "PID", 1)
    assert r["stable"] and r["reason"] == ""
    assert 0.0 < r["h_rms"] < 0.5 and 0.0 <= r["z_peak"] < 0.1 and 0.0 < r["swing_max"] < 1.0


def test_station_keeping_is_measured_once_settled():
    """G2's cell holds 60 s over the sample point with the full canister in the current and measures the
    horizontal error over the settled 30-60 s, not the start-up transient of its first seconds (PID:
    7.5 cm over the first 10 s, 2.0 cm over 30-60 s on the seed plant, issue 31); the claim says which."""
    dipped = next(c for c in X.CELLS if c.name == "dipped")
    assert (dipped.duration, dipped.settle, X.window(dipped)) == (60.0, 30.0, "30-60 s")
    r = X.fly(dipped, "PID", 1)
    assert r["stable"] and r["window"] == "30-60 s"
    assert r["h_rms"] < 0.05 and r["h_rms"] < 0.6 * r["h_rms_start"], r
    g2 = {c["id"]: c for c in claims.claims([], [r])}["G2"]
    assert "over 30-60 s (settled)" in g2["numbers"][0] and "start-up transient" in g2["numbers"][0]
