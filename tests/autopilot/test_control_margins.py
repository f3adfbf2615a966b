"""Loop margins of the default tunings (issue 11): from the linearised closed loop of the code that
flies (the physics step, each controller's step kernel, the rotor lag, the sensor latency), every loop
of every controller keeps >= 30 deg phase margin and >= 20 ms delay margin at the default latency
(1 tick), canister empty and full, and every controller is stable at 10 ms of latency.

Issue 31: the margins of the plant the emulator flies (the embedded default configuration's: rotor
inflow, gyroscopic inertia, the elastic cable ...) as well as the seed's, and the delay margin checked
against what the flying code does: the latency at which the nonlinear closed loop
(``autopilot.loop.ControlLoop``) starts to diverge is the default latency plus the predicted delay
margin, within two control ticks."""
import math

import pytest

from autopilot.control import table
from slung_sitl import margins as M
from slung_sitl import margins_cli

KINDS = table.names()
TICK = 1.0 / M.CONTROL_HZ


@pytest.fixture(scope="module")
def flown():
    out = {}
    for fill in ("empty", "full"):
        op = M.operating_point(fill, "flown")
        out[fill] = (op, M.linear_plant(op))
    return out


def _predicted_onset(op, pm, kind) -> float:
    """Ticks of latency at which the loop goes unstable by the delay margin: the default 1 tick plus the
    smallest delay margin over every loop."""
    ll = M.build_loop(kind, op, 1, plant_model=pm)
    return 1.0 + min(M.margins(ll.loop_gain(loop))["dm_s"] for loop in M.LOOPS) / TICK


@pytest.mark.parametrize("kind", KINDS)
def test_the_flown_plant_diverges_where_its_delay_margin_says(flown, kind):
    """The fast sibling of the latency sweep below: on the plant the emulator flies, with the canister
    empty and full, the flying code is stable two ticks short of the predicted onset and diverges two
    ticks past it."""
    for fill in ("empty", "full"):
        op, pm = flown[fill]
        pred = _predicted_onset(op, pm, kind)
        assert not M.flies_unstable(kind, op, math.floor(pred) - 2), (fill, pred)
        assert M.flies_unstable(kind, op, math.ceil(pred) + 2), (fill, pred)


@pytest.mark.parametrize("kind", KINDS)
def test_the_flown_plant_tolerates_more_latency_than_the_seed(plants, flown, kind):
    """What the rotors' inflow damping (and the physical gyroscopic inertia) buys on the plant that flies:
    its roll and pitch loops tolerate 6-16 ms more delay than the seed plant's with every controller
    (roll, empty / full canister: PID 48 / 45 ms against 37 / 33, PD-ADRC 50 / 41 against 35 / 25, LQR
    40 / 39 against 34 / 32); and the flying PID, roll-limited there, flies with 44 ms of sensor latency
    (the seed's plant: unstable from 34 ms). A rotor-inflow rate term of the wrong sign takes that away."""
    for fill in ("empty", "full"):
        for loop in ("roll", "pitch"):
            dm = {}
            for name, (op, pm) in (("flown", flown[fill]), ("seed", plants[fill])):
                dm[name] = M.margins(M.build_loop(kind, op, 1, plant_model=pm).loop_gain(loop))["dm_s"]
            assert dm["flown"] > dm["seed"] + 0.005, (fill, loop, dm)
    if kind == "PID":
        assert not M.flies_unstable(kind, flown["empty"][0], 22)          # 44 ms


def test_on_10_m_of_line_the_flying_code_diverges_where_its_delay_margin_says():
    """Issue 29: the margins per cable length (``--length``) still predict what flies. On 10 m of line
    (the plant linearised there, the LQR re-designed at it as the vehicle flies it), full canister: a
    closed-loop latency sweep of the flying code finds the first unstable latency within two ticks of 1 tick
    + the smallest delay margin (measured: predicted 21.6 ticks, the sweep's and the linear loop's 22)."""
    op = M.operating_point("full", "flown", length=10.0)
    assert op.params.cable_length == 10.0 and op.home[2] >= 11.6       # the canister clear of the ground
    pm = M.linear_plant(op)
    pred = _predicted_onset(op, pm, "LQR")
    assert 15 < pred < 30, pred
    onset = next(L for L in range(math.floor(pred) - 3, math.ceil(pred) + 6) if M.flies_unstable("LQR", op, L))
    assert onset > math.floor(pred) - 3 and abs(onset - pred) <= 2.0, (onset, pred)
    assert abs(M.onset_latency("LQR", op, plant_model=pm) - onset) <= 1, onset


def test_the_lqr_designed_at_0_25_m_is_unstable_on_a_long_line_and_re_designed_is_not():
    """Why the LQR's model follows the winch's line (``set_line_length``): its swing feedback designed for
    0.25 m is unstable on 5 m of line; re-designed at 5 m it keeps the margins it has at 0.25 m."""
    op = M.operating_point("empty", "flown", length=5.0)
    pm = M.linear_plant(op)
    assert M.build_loop("LQR", op, 1, plant_model=pm).stable()
    real = M.make_controller

    class At025:                    # the controller as it was: set_line_length ignored
        def __init__(self, kind, **g):
            self.c = real(kind, **g)

        def __getattr__(self, name):
            return getattr(self.c, name)

        def set_line_length(self, length):
            pass
    try:
        M.make_controller = At025
        assert not M.build_loop("LQR", op, 1, plant_model=pm).stable()
    finally:
        M.make_controller = real
    ll = M.build_loop("LQR", op, 1, plant_model=pm)
    for loop in M.LOOPS:
        m = M.margins(ll.loop_gain(loop))
        assert m["pm_deg"] >= M.REQUIRED_PM and m["dm_s"] >= M.REQUIRED_DM and m["gm_db"] > 3.0, (loop, m)


@pytest.mark.slow
@pytest.mark.parametrize("plant", M.PLANTS)
@pytest.mark.parametrize("kind", KINDS)
def test_latency_sweep_onset_matches_the_delay_margin(kind, plant):
    """A closed-loop latency sweep of the flying code (every tick around the prediction) finds the first
    unstable latency within two ticks of 1 tick + the smallest delay margin, canister empty and full,
    on both plants; and the linearised loop's own onset agrees with it."""
    for fill in ("empty", "full"):
        op = M.operating_point(fill, plant)
        pm = M.linear_plant(op)
        pred = _predicted_onset(op, pm, kind)
        onset = next(L for L in range(max(0, math.floor(pred) - 4), math.ceil(pred) + 6)
                     if M.flies_unstable(kind, op, L))
        assert abs(onset - pred) <= 2.0, (fill, onset, pred)
        assert abs(M.onset_latency(kind, op, plant_model=pm) - onset) <= 1, (fill, onset)


@pytest.fixture(scope="module")
def plants():
    out = {}
    for fill in ("empty", "full"):
        op = M.operating_point(fill)
        out[fill] = (op, M.linear_plant(op))
    return out


@pytest.mark.parametrize("fill", ["empty", "full"])
@pytest.mark.parametrize("kind", KINDS)
def test_default_tuning_keeps_30_deg_and_20_ms_on_every_loop(flown, kind, fill):
    op, pm = flown[fill]
    ll = M.build_loop(kind, op, 1, plant_model=pm)
    assert ll.stable()
    for loop in M.LOOPS:
        m = M.margins(ll.loop_gain(loop))
        if math.isnan(m["pm_deg"]):
            continue            # no gain crossover
        assert m["pm_deg"] >= M.REQUIRED_PM, (loop, m)
        assert m["dm_s"] >= M.REQUIRED_DM, (loop, m)
        assert m["gm_db"] > 3.0, (loop, m)


@pytest.mark.parametrize("kind", KINDS)
def test_every_controller_is_stable_with_10_ms_latency(plants, flown, kind):
    for fill in ("empty", "full"):
        for op, pm in (plants[fill], flown[fill]):
            assert M.build_loop(kind, op, 5, plant_model=pm).stable(), (fill, op.name)


def test_the_former_pd_adrc_tuning_fails_the_requirement(plants):
    """k1 120 / w0 73 (the observer slower than the inner loop, with the 44 ms rotor lag): PM about
    7 deg and a few ms of delay margin at 1 tick, unstable at 10 ms -- what the issue measured."""
    op, pm = plants["empty"]
    old = dict(ADRC_K1_RP=120.0, ADRC_K2_RP=3.77, ADRC_W0_RP=73.0, ADRC_K1_YAW=15.0, ADRC_W0_YAW=40.0)
    m = M.margins(M.build_loop("ADRC", op, 1, plant_model=pm, **old).loop_gain("roll"))
    assert m["pm_deg"] < 15.0 and m["dm_s"] < 0.006
    assert not M.build_loop("ADRC", op, 5, plant_model=pm, **old).stable()


def test_delay_margin_shrinks_by_the_added_latency(plants):
    """The delay margin is the extra delay the loop tolerates: 2 more ticks of latency take ~4 ms off."""
    op, pm = plants["empty"]
    d = [M.margins(M.build_loop("PID", op, lat, plant_model=pm).loop_gain("roll"))["dm_s"] for lat in (0, 2)]
    assert d[0] - d[1] == pytest.approx(0.004, abs=0.0015)


def test_the_anti_swing_term_destabilises_the_slow_attitude_loops(plants):
    """Why SWING_DAMP is 0 by default: moving the velocity set-point with the canister's relative
    velocity (1/s) is positive feedback at the pendulum frequency once the attitude loop lags it, as
    the margin-tuned PD-ADRC's does (a 50 deg limit cycle in the mission); the LQR, which has the
    load's swing in its own state, stays stable."""
    op, pm = plants["empty"]
    assert not M.build_loop("ADRC", op, 1, plant_model=pm, swing=1.0).stable()
    assert M.build_loop("ADRC", op, 1, plant_model=pm, swing=0.0).stable()
    assert M.build_loop("LQR", op, 1, plant_model=pm, swing=1.0).stable()


def test_the_flown_plant_is_the_configuration_s():
    """``flown`` is what ``build_vehicle`` flies: the embedded default's realistic terms at its 2 ms step
    (the elastic cable's linear model keeps the canister's vertical offset); ``seed`` is the seed's."""
    from autopilot import config as cfgmod
    f, s = M.plant_params("flown"), M.plant_params("seed")
    assert f == cfgmod.load().plant and f.rotor_inflow and f.cable_elastic and f.integration_dt == 0.002
    assert s == M.PlantParams.from_seed()
    assert M.operating_point("empty", "flown").n_x == 22 and M.operating_point("empty", "seed").n_x == 20


def test_margins_command_reports_both_plants_and_reads_a_config(capsys, tmp_path):
    import argparse
    cfg = tmp_path / "seedish.yaml"
    cfg.write_text("plant: seed\n")
    p = argparse.ArgumentParser()
    margins_cli.configure(p)
    assert margins_cli.run(p.parse_args(["--controller", "pid", "--latency", "1", "--fill", "empty",
                               "--config", str(cfg)])) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| flown") or r.startswith("| seed")]
    flown_rows = [r.split("|")[2:] for r in rows if r.startswith("| flown")]
    seed_rows = [r.split("|")[2:] for r in rows if r.startswith("| seed")]
    # ``plant: seed`` at the config's 2 ms step: not the seed's 1 kHz plant, but its margins within a hair
    assert len(flown_rows) == len(seed_rows) == len(M.LOOPS)
    for a, b in zip(flown_rows, seed_rows):
        assert a[:7] == b[:7]
        assert float(a[9]) == pytest.approx(float(b[9]), rel=0.05)


def test_margins_command_reports_per_cable_length(capsys):
    """``--length 0.25,5``: one table per length, its rows saying the length; at 0.25 m the default's."""
    import argparse
    p = argparse.ArgumentParser()
    margins_cli.configure(p)
    base = ["--controller", "lqr", "--latency", "1", "--fill", "full", "--plant", "flown"]
    assert margins_cli.run(p.parse_args(base)) == 0
    default = [r.split("|")[1:] for r in capsys.readouterr().out.splitlines() if r.startswith("| flown")]
    assert margins_cli.run(p.parse_args(base + ["--length", "0.25,5"])) == 0
    rows = [r.split("|")[1:] for r in capsys.readouterr().out.splitlines() if r.startswith("| flown")]
    assert [r[3].strip() for r in rows] == ["0.25"] * len(M.LOOPS) + ["5"] * len(M.LOOPS)
    assert rows[:len(M.LOOPS)] == default
    assert all(r[7].strip() == "stable" for r in rows)
    assert rows[len(M.LOOPS):] != default


@pytest.mark.parametrize("argv, expect", [(["--latency", "99"], "--latency"), (["--controller", "fuzzy"], "fuzzy"),
                                          (["--fill", "half"], "half"), (["--swing", "9"], "--swing"),
                                          (["--plant", "wooden"], "wooden"), (["--length", "50"], "--length"),
                                          (["--length", "nan"], "--length"), (["--length", "x"], "x"),
                                          (["--config", "/nonexistent/x.yaml"], "x.yaml")])
def test_margins_command_rejects_bad_input_in_one_line(capsys, argv, expect):
    import argparse
    p = argparse.ArgumentParser()
    margins_cli.configure(p)
    assert margins_cli.run(p.parse_args(argv)) == 2
    err = capsys.readouterr().err
    assert expect in err and err.count("\n") == 1
