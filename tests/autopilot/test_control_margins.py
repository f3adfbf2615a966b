"""Loop margins of the default tunings (issue 11): from the linearised closed loop of the code that
flies (the physics step, each controller's step kernel, the rotor lag, the sensor latency), every loop
of every controller keeps >= 30 deg phase margin and >= 20 ms delay margin at the default latency
(1 tick), canister empty and full, and every controller is stable at 10 ms of latency."""
import math

import pytest

from autopilot.control import table
from slung_sitl import margins as M

KINDS = table.names()


@pytest.fixture(scope="module")
def plants():
    out = {}
    for fill in ("empty", "full"):
        op = M.operating_point(fill)
        out[fill] = (op, M.linear_plant(op))
    return out


@pytest.mark.parametrize("fill", ["empty", "full"])
@pytest.mark.parametrize("kind", KINDS)
def test_default_tuning_keeps_30_deg_and_20_ms_on_every_loop(plants, kind, fill):
    op, pm = plants[fill]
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
def test_every_controller_is_stable_with_10_ms_latency(plants, kind):
    for fill in ("empty", "full"):
        op, pm = plants[fill]
        assert M.build_loop(kind, op, 5, plant_model=pm).stable(), fill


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


@pytest.mark.parametrize("argv, expect", [(["--latency", "99"], "--latency"), (["--controller", "fuzzy"], "fuzzy"),
                                          (["--fill", "half"], "half"), (["--swing", "9"], "--swing")])
def test_margins_command_rejects_bad_input_in_one_line(capsys, argv, expect):
    import argparse
    p = argparse.ArgumentParser()
    M.configure(p)
    assert M.run(p.parse_args(argv)) == 2
    err = capsys.readouterr().err
    assert expect in err and err.count("\n") == 1
