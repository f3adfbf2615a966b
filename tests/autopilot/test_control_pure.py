"""The shared control pieces, called as the controllers call them (the numba functions of
autopilot.control.common): signs, limits, inverses (ERRATA §1-2), anti-windup, the output stage."""
import math

import numpy as np
import pytest

from autopilot.control import CascadePID, PDADRC, Setpoint, table
from autopilot.control.common import (Frame, actuate, attitude_from_force, euler_rates, limit_tilt,
                                      mixer_forward, mixer_inverse, mixer_saturating, motor_model_step,
                                      motor_speed, motor_voltage, position_loop, wrap_pi)
from autopilot.layout import E, GC, LG, LS, OUT, SC, SP
from physics import PlantParams, rotation_matrix

FR = Frame.from_plant()
G = FR.vector()
P = PlantParams.from_seed()


def _sat(U, w2max):
    w = np.zeros(4)
    mixer_saturating(G, *U, w2max, w)
    return w


def test_mixer_inverse_is_inverse_of_forward():
    rng = np.random.default_rng(1)
    for _ in range(50):
        w = rng.uniform(2e4, 8e4, 4)
        U = mixer_forward(G, *w)
        assert np.allclose(mixer_inverse(G, *U), w, rtol=1e-12)


def test_mixer_signs_follow_plus_layout():
    h = FR.hover_speed(1.1) ** 2
    # +U2 (roll) speeds up motor 4 (left, +y) and slows motor 2 (right)
    w = mixer_inverse(G, 4 * FR.b * h, 0.01, 0.0, 0.0)
    assert w[3] > h > w[1] and w[0] == pytest.approx(h) and w[2] == pytest.approx(h)
    # +U3 (pitch) speeds up motor 3 (rear) and slows motor 1 (front)
    w = mixer_inverse(G, 4 * FR.b * h, 0.0, 0.01, 0.0)
    assert w[2] > h > w[0]
    # +U4 (yaw) speeds up the CW motors 2 and 4
    w = mixer_inverse(G, 4 * FR.b * h, 0.0, 0.0, 0.01)
    assert w[1] > h and w[3] > h and w[0] < h and w[2] < h


def test_mixer_inverse_clips_negative_squares():
    w = mixer_inverse(G, 0.5, 0.3, 0.0, 0.0)
    assert min(w) == 0.0 and all(x >= 0.0 for x in w)


def test_saturating_mixer_stays_in_limits_and_keeps_attitude_first():
    wmax = motor_speed(G, 12.0) ** 2
    rng = np.random.default_rng(2)
    for _ in range(200):
        U = (rng.uniform(0, 30), rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.3, 0.3))
        w = _sat(U, wmax)
        assert all(-1e-9 <= x <= wmax * (1 + 1e-12) for x in w)
    # a feasible command passes unchanged
    h = FR.hover_speed(1.1) ** 2
    U = (4 * FR.b * h, 0.02, -0.01, 0.005)
    assert np.allclose(mixer_forward(G, *_sat(U, wmax)), U, rtol=1e-9, atol=1e-12)
    # full thrust + roll: roll torque kept, thrust reduced, yaw dropped first
    U = (4 * FR.b * wmax, 0.3, 0.0, 0.05)
    Ua = mixer_forward(G, *_sat(U, wmax))
    assert Ua[1] == pytest.approx(0.3) and Ua[0] < U[0] and abs(Ua[3]) < 0.05
    # roll/pitch beyond what the motors can spread: scaled down together, the ratio kept
    U = (4 * FR.b * h, 2.0, 1.0, 0.0)
    Ua = mixer_forward(G, *_sat(U, wmax))
    assert Ua[1] < 2.0 and Ua[1] / Ua[2] == pytest.approx(2.0)


def test_motor_inverse_matches_plant_steady_state():
    for om in (0.0, 100.0, 223.0, 300.0):
        assert motor_voltage(G, om, 0.0) == pytest.approx(P.motor_steady_voltage(om), rel=1e-12)
        assert motor_speed(G, motor_voltage(G, om, 0.0)) == pytest.approx(om, abs=1e-9)
    # the feed-forward term adds J_TP R/(K_M eta N) dOmega/dt
    k = P.j_tp * P.motor_resistance / (P.motor_km * P.motor_efficiency * P.motor_gear_ratio)
    assert motor_voltage(G, 200.0, 1000.0) - motor_voltage(G, 200.0, 0.0) == pytest.approx(k * 1000.0)


def test_output_stage_saturates_voltages_to_the_battery():
    S = np.zeros(SC.SIZE)
    out = np.zeros(OUT.SIZE)
    Gf = G.copy()
    Gf[GC.MOT_FF] = 1.0
    # far more thrust than 12 V can give: every motor at the battery voltage, no more
    actuate(S, Gf, 200.0, 0.0, 0.0, 0.0, 12.0, 0.002, out)
    assert np.allclose(out[:4], 12.0) and out[:4].max() <= 12.0
    # hover command right after a much faster command: the rotor-deceleration feed-forward would ask
    # for a negative voltage on the motors: 0 V (the rest stay inside [0, 12])
    h = FR.hover_speed(1.1) ** 2
    S[SC.OMP:SC.OMP + 4] = (2e4, math.sqrt(h), math.sqrt(h), math.sqrt(h))
    actuate(S, Gf, 4 * FR.b * h, 0.0, 0.0, 0.0, 12.0, 0.002, out)
    assert out[0] == 0.0 and np.all((0.0 < out[1:4]) & (out[1:4] < 12.0))
    assert np.array_equal(S[SC.LV:SC.LV + 4], out[:4])


def test_motor_time_constant_about_44_ms_and_model_settles():
    om_h = FR.hover_speed(1.1)
    assert FR.motor_time_constant(om_h) == pytest.approx(0.044, abs=0.003)
    om = np.zeros(4)
    v = np.full(4, motor_voltage(G, om_h, 0.0))
    for k in range(1000):
        motor_model_step(G, om, v, 0.001)
        if k == 43:                      # one time constant: ~63 % of the way
            assert om[0] == pytest.approx(0.63 * om_h, rel=0.08)
    assert om[0] == pytest.approx(om_h, rel=1e-6)


@pytest.mark.parametrize("psi", [0.0, 0.7, -2.0, 3.0])
def test_attitude_from_force_reproduces_the_force_direction(psi):
    rng = np.random.default_rng(3)
    for _ in range(20):
        f = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(8, 15)])
        U1, phi, th = attitude_from_force(*f, psi, math.radians(60))
        assert U1 == pytest.approx(np.linalg.norm(f))
        assert np.allclose(U1 * rotation_matrix(phi, th, psi)[:, 2], f, atol=1e-9)


def test_attitude_from_force_signs_enu_flu():
    # +x demand at psi = 0: pitch positive (nose down in FLU tilts thrust to +x)
    _, phi, th = attitude_from_force(1.0, 0.0, 10.0, 0.0, 1.0)
    assert th > 0 and phi == pytest.approx(0.0)
    # +y demand at psi = 0: roll NEGATIVE (a positive roll about +x tilts thrust to -y)
    _, phi, th = attitude_from_force(0.0, 1.0, 10.0, 0.0, 1.0)
    assert phi < 0 and th == pytest.approx(0.0, abs=1e-12)
    assert rotation_matrix(0.1, 0.0, 0.0)[1, 2] < 0          # R e3 for +phi points to -y
    # small-angle form of ERRATA §2
    ux, uy, psi, g = 0.3, -0.2, 0.4, 9.8
    _, phi, th = attitude_from_force(ux, uy, g, psi, 1.0)
    assert phi == pytest.approx((ux * math.sin(psi) - uy * math.cos(psi)) / g, rel=0.02)
    assert th == pytest.approx((ux * math.cos(psi) + uy * math.sin(psi)) / g, rel=0.02)


def test_tilt_limit():
    tmax = math.radians(30)
    U1, phi, th = attitude_from_force(100.0, 50.0, 10.0, 0.3, tmax)
    tilt = math.acos(math.cos(phi) * math.cos(th))
    assert tilt == pytest.approx(tmax, abs=1e-9)
    assert U1 == pytest.approx(10.0 / math.cos(tmax))      # vertical force kept
    p, t = limit_tilt(0.8, 0.6, tmax)
    assert math.acos(math.cos(p) * math.cos(t)) <= tmax + 1e-6 and p / t == pytest.approx(0.8 / 0.6)
    assert limit_tilt(0.1, 0.1, tmax) == (0.1, 0.1)
    assert attitude_from_force(1.0, 0.0, -5.0, 0.0, tmax)[0] == 0.0   # no downward thrust


def test_euler_rates_are_T_theta_omega():
    phi, th = 0.3, -0.4
    sf, cf, tt, ct = math.sin(phi), math.cos(phi), math.tan(th), math.cos(th)
    T = np.array([[1, sf * tt, cf * tt], [0, cf, -sf], [0, sf / ct, cf / ct]])
    w = np.array([0.2, -0.5, 0.9])
    assert np.allclose(euler_rates(phi, th, *w), T @ w)


def test_wrap_pi():
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_pi(-0.1) == pytest.approx(-0.1)
    assert wrap_pi(math.pi) == pytest.approx(-math.pi)


def _loop_gains(kp=2.0, ki=1.0, kd=0.5, imax=0.3, umax=1.0, leash=1.0):
    Gl = np.zeros(GC.SIZE)
    Gl[GC.LX:GC.LX + LG.SIZE] = (kp, ki, kd, imax, umax, leash)
    return Gl


def test_position_loop_law_and_integrator_limit():
    Gl, S = _loop_gains(), np.zeros(SC.SIZE)
    u = position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.1, True, 0.2, True, 0.3, 0.05, 0.01, 0.0)
    i = 1.0 * 0.2 * 0.01
    assert S[SC.LX + LS.I] == pytest.approx(i)
    assert u == pytest.approx(2.0 * 0.2 + i + 0.5 * (0.3 - 0.1) + 0.05)
    for _ in range(10000):          # a long-held error: the integrator stops at IMAX
        position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.0, True, 0.2, True, 0.0, 0.0, 0.01, 0.0)
    assert S[SC.LX + LS.I] == pytest.approx(0.3)


def test_position_loop_anti_windup():
    Gl = _loop_gains(umax=0.1)
    # output clipped in the direction of the error: the integrator does not move
    S = np.zeros(SC.SIZE)
    u = position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.0, True, 5.0, True, 0.0, 0.0, 0.01, 0.0)
    assert u == 0.1 and S[SC.LX + LS.I] == 0.0
    # downstream saturated towards the error (tilt limit): frozen; saturated the other way: integrates
    Gl = _loop_gains()
    S = np.zeros(SC.SIZE)
    position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.0, True, 0.1, True, 0.0, 0.0, 0.01, 1.0)
    assert S[SC.LX + LS.I] == 0.0
    position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.0, True, 0.1, True, 0.0, 0.0, 0.01, -1.0)
    assert S[SC.LX + LS.I] > 0.0


def test_position_loop_velocity_mode_target_on_a_leash():
    Gl, S = _loop_gains(leash=0.5), np.zeros(SC.SIZE)
    for _ in range(100):            # 1 m/s for 1 s while the vehicle does not move
        position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.0, False, 0.0, True, 1.0, 0.0, 0.01, 0.0)
    assert S[SC.LX + LS.HAS_TGT] == 1.0 and S[SC.LX + LS.TGT] == pytest.approx(0.5)
    position_loop(S, Gl, SC.LX, GC.LX, 0.0, 0.0, True, 0.0, False, 0.0, 0.0, 0.01, 0.0)
    assert S[SC.LX + LS.HAS_TGT] == 0.0          # a position target ends velocity mode


@pytest.mark.parametrize("cls", [CascadePID, PDADRC])
def test_first_step_after_reset_outputs_the_pending_command(cls):
    """Bumpless start: the reset kernel sets the state so that the step kernel's first output is the
    requested command, whatever the set-point asks for."""
    c = cls()
    c.prepare(0.002)
    est = np.zeros(E.SIZE)
    est[E.POS + 2], est[E.VBUS], est[E.EUL + 2] = 2.0, 12.0, 0.4
    U0 = np.array([11.0, 0.01, -0.02, 0.003])
    kind = table.type_of(c)
    table.reset(kind, c.S, c.G, est, U0, True, c.S, False)
    sp = np.zeros(SP.SIZE)
    flags = Setpoint(pos=np.array([1.0, -1.0, 3.0]), yaw=-0.5).pack(sp)
    out = np.zeros(OUT.SIZE)
    table.step(kind, c.S, c.G, est, sp, flags, 0.002, out)
    assert np.array_equal(out[OUT.U:OUT.U + 4], U0)
    assert c.yaw_target == -0.5
    table.step(kind, c.S, c.G, est, sp, flags, 0.002, out)
    assert not np.array_equal(out[OUT.U:OUT.U + 4], U0)       # then the law acts
