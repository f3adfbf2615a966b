"""Control over a cable of changing length (issue 29 part 3), flown through the real vehicle
(``build_vehicle`` with a winch configuration, DO_WINCH through the VehicleAPI).

The input shaper re-tunes with the line: its pendulum is the line out (the drum's encoder) plus the
attachment offset, read at each navigation tick when a winch exists. Measured (seed 0, empty canister, 5 m
of line paid out at 8 m, a GUIDED 10 m leg East; max cable angle from the vertical; "stop" = the shaped
reference has arrived):

==========  ==============================  ==============================
 controller  shaper following the line        shaper at the 0.25 m tuning
==========  ==============================  ==============================
 PID         leg 5.2 deg, after stop 0.8      leg 23.4, after stop 21.6
 PD-ADRC     leg 5.9, after stop 1.1          leg 23.4, after stop 21.4
 LQR         leg 8.9, after stop 10.8         leg 28.8, after stop 36.4
==========  ==============================  ==============================

(shaped period 4.30 s at 5.04 m against 1.05 s; the leg takes 9.5 s against 6.3 s)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.modes import Mode
from autopilot.navigator import impulses, pendulum_omega
from autopilot.sitl import build_vehicle
from test_swing_shaping import swing_of_leg, take_off

SHAPED_AFTER_MAX_DEG = 4.0        # after the stop, the shaper following the 5 m line (measured <= 1.1)
UNSHAPED_AFTER_MIN_DEG = 12.0     # the same with the 0.25 m tuning (measured >= 21.4)


def _winch_vehicle(tmp_path, controller, max_length):
    tmp_path.mkdir(parents=True, exist_ok=True)
    cfg = tmp_path / "winch.yaml"
    cfg.write_text(f"plant:\n  winch: {{enabled: 1, max_length: {max_length}}}\n")
    return build_vehicle(str(cfg), controller=controller, seed=0)


def fly_leg_on_a_long_line(tmp_path, controller, follow: bool, line=5.0, alt=8.0, leg=10.0) -> dict:
    """Pay out to ``line`` m at ``alt`` m, wait 20 s, fly ``leg`` m East; the swing (deg) during the leg
    and in the 10 s after the stop; ``follow`` False: the shaper kept at the configured 0.25 m cable."""
    v = _winch_vehicle(tmp_path, controller, line + 1.0)
    if not follow:
        v._retune_shaper = lambda: None
    take_off(v, alt)
    assert v.do_winch(1, 1, line - 0.25, 0.0).ok          # RELATIVE_LENGTH_CONTROL
    v.advance(20.0)
    length, shaper_length, period = v.loop.outputs().line_length, v.shaper.length, v.shaper.period
    t, swing, t_stop = swing_of_leg(v, (v.home[0] + leg, v.home[1], v.home[2] + alt), 40.0)
    return {"line": length, "shaper_length": shaper_length, "period": period, "vehicle": v,
            "leg": float(swing[t <= t_stop].max()), "after": float(swing[t > t_stop].max())}


@pytest.mark.parametrize("controller", ["pid", "adrc"])
def test_a_leg_on_5_m_of_line_swings_less_with_the_shaper_following_the_length(tmp_path, controller):
    """The shaper re-tuned to the 5 m line leaves the canister nearly still after a 10 m leg; the 0.25 m
    tuning (a period a quarter of the pendulum's) leaves it swinging > 12 deg."""
    f = fly_leg_on_a_long_line(tmp_path / "f", controller, True)
    v = f["vehicle"]
    assert abs(f["line"] - 5.0) < 0.02
    r_pen = v.loop.controller.frame.r_pen
    assert f["shaper_length"] == pytest.approx(f["line"] + r_pen, abs=1e-9)
    m = v.loop.estimate.payload_mass
    frame = v.loop.controller.frame
    expect = impulses(2, pendulum_omega(f["shaper_length"], frame.g, frame.mass, m), 0.0)[0]
    assert f["period"] == pytest.approx(expect, rel=1e-6) and f["period"] > 4.0
    b = fly_leg_on_a_long_line(tmp_path / "b", controller, False)
    assert b["shaper_length"] == pytest.approx(0.25 + r_pen)
    assert f["after"] <= SHAPED_AFTER_MAX_DEG, f
    assert b["after"] >= UNSHAPED_AFTER_MIN_DEG, b
    assert f["leg"] < b["leg"]


def test_the_shaper_s_ring_holds_the_longest_line_s_period(tmp_path):
    """With a drum the shaper's history is sized for the drum's longest line (its period at 10.05 m,
    the lightest load); without one for the fixed cable, as before."""
    v = _winch_vehicle(tmp_path, "pid", 10.0)
    dt, g = v.loop.dt, v.loop.controller.frame.g
    assert v.shaper.capacity == math.ceil(2 * math.pi / math.sqrt(g / 10.05) / dt) + 2
    d = build_vehicle(seed=0)
    assert d.shaper.capacity == math.ceil(2 * math.pi / math.sqrt(g / 0.30) / dt) + 2


# ---- 0.25 m -> 10 m -> 0.25 m at WINCH_RATE_MAX, full canister, over the pond's current -------------
POND_POINT = (-45.0, 0.0, 9.5)        # m: 45 m west of home over the Round Pond; at 10 m of line the
                                      # canister hangs 0.15 m under its surface (-0.4 m), in the current


def fly_line_out_and_in(tmp_path, controller) -> dict:
    """GUIDED hold at :data:`POND_POINT` with the canister full; DO_WINCH RATE_CONTROL at +WINCH_RATE_MAX
    (1 m/s) to the drum's 10 m end, 10 s there dipped in the 0.7 m/s current, -WINCH_RATE_MAX back to
    0.25 m, 10 s more. Per phase (``out``, ``dipped``, ``in``, ``after``): the largest swing (deg),
    horizontal and vertical distance from the held point (m) and tilt (deg), sampled every 50 ms."""
    v = _winch_vehicle(tmp_path, controller, 10.0)
    v.loop.reset(v.loop.state.replace(fill_volume=v.loop.plant.params.canister_volume))
    take_off(v, POND_POINT[2])
    assert v.reposition(POND_POINT).ok
    v.advance(25.0)
    phases: dict[str, dict] = {}

    def run(seconds, name):
        worst = {"swing": 0.0, "h": 0.0, "z": 0.0, "tilt": 0.0}
        for _ in range(int(round(seconds / 0.05))):
            v.advance(0.05)
            o, s = v.loop.outputs(), v.loop.state
            assert np.all(np.isfinite(s.as_array())) and v.armed and v.mode == Mode.GUIDED and not o.landed
            for k, x in (("swing", math.degrees(o.cable_angle)),
                         ("h", math.hypot(s.pos[0] - POND_POINT[0], s.pos[1] - POND_POINT[1])),
                         ("z", abs(s.pos[2] - POND_POINT[2])),
                         ("tilt", math.degrees(max(abs(s.euler[0]), abs(s.euler[1]))))):
                worst[k] = max(worst[k], x)
        phases[name] = worst
    assert v.do_winch(1, 2, 0.0, 1.0).ok                 # RATE_CONTROL, payout at WINCH_RATE_MAX
    run(12.0, "out")
    o = v.loop.outputs()
    assert abs(o.line_length - 10.0) < 0.01 and o.load_pos[2] < v.loop.plant.environment.water[0].surface_z
    run(10.0, "dipped")
    assert v.do_winch(1, 2, 0.0, -1.0).ok
    run(12.0, "in")
    assert abs(v.loop.outputs().line_length - 0.25) < 0.01
    run(10.0, "after")
    return phases


@pytest.mark.parametrize("controller", ["pid", "adrc", "lqr"])
def test_every_controller_holds_while_the_line_goes_to_10_m_and_back(tmp_path, controller):
    """No controller diverges: within 0.6 m and 0.3 m of the held point, tilted less than 20 deg, and
    settled 10 s after the line is back (swing < 6 deg, within 0.1 m). Measured (seed 0; swing / distance
    / height / tilt at worst): out PID 4.0 deg / 0.03 / 0.05 m / 0.5 deg, ADRC 4.0 / 0.04 / 0.10 / 0.5,
    LQR 4.3 / 0.07 / 0.05 / 1.4; dipped 10.2-10.5 deg (the current's drag); in (reeling a swinging
    canister in pumps its angle, about as L^-3/4) PID 39.7 deg / 0.13 / 0.11 m / 13.0 deg, ADRC 23.8 /
    0.19 / 0.11 / 8.4, LQR 9.9 / 0.50 / 0.12 / 3.3 (its model designed at 0.25 m: 94 deg, 27.6 deg of
    tilt, 0.55 m of height lost); after PID 1.1 deg / 0.02 m, ADRC 4.8 / 0.07, LQR 0.4 / 0.005."""
    p = fly_line_out_and_in(tmp_path, controller)
    for name, w in p.items():
        assert w["h"] < 0.6 and w["z"] < 0.3 and w["tilt"] < 20.0, (name, w)
    assert p["after"]["swing"] < 6.0 and p["after"]["h"] < 0.1, p["after"]
    assert p["in"]["swing"] < (20.0 if controller == "lqr" else 60.0), p["in"]
