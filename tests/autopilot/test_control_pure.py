"""Pure-function checks of the shared control pieces: signs, limits, inverses (ERRATA §1-2)."""
import math

import numpy as np
import pytest

from autopilot.control.common import (Frame, MotorModel, attitude_from_force, euler_rates, limit_tilt,
                                      mixer_forward, mixer_inverse, mixer_saturating, motor_speed,
                                      motor_voltage, motor_voltages, wrap_pi)
from physics import PlantParams, rotation_matrix

FR = Frame.from_plant()
P = PlantParams.from_seed()


def test_mixer_inverse_is_inverse_of_forward():
    rng = np.random.default_rng(1)
    for _ in range(50):
        w = rng.uniform(2e4, 8e4, 4)
        U = mixer_forward(FR, *w)
        assert np.allclose(mixer_inverse(FR, *U), w, rtol=1e-12)


def test_mixer_signs_follow_plus_layout():
    h = FR.hover_speed(1.1) ** 2
    # +U2 (roll) speeds up motor 4 (left, +y) and slows motor 2 (right)
    w = mixer_inverse(FR, 4 * FR.b * h, 0.01, 0.0, 0.0)
    assert w[3] > h > w[1] and w[0] == pytest.approx(h) and w[2] == pytest.approx(h)
    # +U3 (pitch) speeds up motor 3 (rear) and slows motor 1 (front)
    w = mixer_inverse(FR, 4 * FR.b * h, 0.0, 0.01, 0.0)
    assert w[2] > h > w[0]
    # +U4 (yaw) speeds up the CW motors 2 and 4
    w = mixer_inverse(FR, 4 * FR.b * h, 0.0, 0.0, 0.01)
    assert w[1] > h and w[3] > h and w[0] < h and w[2] < h


def test_mixer_inverse_clips_negative_squares():
    w = mixer_inverse(FR, 0.5, 0.3, 0.0, 0.0)
    assert min(w) == 0.0 and all(x >= 0.0 for x in w)


def test_saturating_mixer_stays_in_limits_and_keeps_attitude_first():
    wmax = motor_speed(FR, 12.0) ** 2
    rng = np.random.default_rng(2)
    for _ in range(200):
        U = (rng.uniform(0, 30), rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.3, 0.3))
        w = mixer_saturating(FR, *U, wmax)
        assert all(-1e-9 <= x <= wmax * (1 + 1e-12) for x in w)
    # a feasible command passes unchanged
    h = FR.hover_speed(1.1) ** 2
    U = (4 * FR.b * h, 0.02, -0.01, 0.005)
    assert np.allclose(mixer_forward(FR, *mixer_saturating(FR, *U, wmax)), U, rtol=1e-9, atol=1e-12)
    # full thrust + roll: roll torque kept, thrust reduced, yaw dropped first
    U = (4 * FR.b * wmax, 0.3, 0.0, 0.05)
    Ua = mixer_forward(FR, *mixer_saturating(FR, *U, wmax))
    assert Ua[1] == pytest.approx(0.3) and Ua[0] < U[0] and abs(Ua[3]) < 0.05


def test_motor_inverse_matches_plant_steady_state():
    for om in (0.0, 100.0, 223.0, 300.0):
        assert motor_voltage(FR, om) == pytest.approx(P.motor_steady_voltage(om), rel=1e-12)
        assert motor_speed(FR, motor_voltage(FR, om)) == pytest.approx(om, abs=1e-9)
    # the feed-forward term adds J_TP R/(K_M eta N) dOmega/dt
    k = P.j_tp * P.motor_resistance / (P.motor_km * P.motor_efficiency * P.motor_gear_ratio)
    assert motor_voltage(FR, 200.0, 1000.0) - motor_voltage(FR, 200.0) == pytest.approx(k * 1000.0)
    v = motor_voltages(FR, [0.0, 1e6, 4e4, 4e4], 12.0, domega=[-1e6, 0, 0, 0])
    assert v[0] == 0.0 and v[1] == 12.0 and 0 < v[2] < 12.0


def test_motor_time_constant_about_44_ms_and_model_settles():
    om_h = FR.hover_speed(1.1)
    assert FR.motor_time_constant(om_h) == pytest.approx(0.044, abs=0.003)
    m = MotorModel(FR, 0.0)
    v = motor_voltage(FR, om_h)
    for _ in range(1000):
        m.step([v] * 4, 0.001)
    assert m.om[0] == pytest.approx(om_h, rel=1e-6)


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
