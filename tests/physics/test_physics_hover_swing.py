"""Hover trim and small-angle swing periods against closed-form values."""
import math

import numpy as np
import pytest

from physics import Environment, Plant
from physics_helpers import no_drag_params


def _swing_period(plant: Plant, th0: float, n_steps: int = 6000):
    """Release the load displaced by th0 in x (at rest) from the hover trim; mean period between upward
    zero crossings of the load-minus-quad x offset (linear interpolation: error << 1e-6 s)."""
    s, v = plant.trim_hover(pos=(0, 0, 5.0))
    P = plant.params
    att = s.pos + np.array([0, 0, -P.cable_r_pen])
    s = s.replace(load_pos=att + P.cable_length * np.array([math.sin(th0), 0, -math.cos(th0)]))
    ts, xs = np.empty(n_steps), np.empty(n_steps)
    for k in range(n_steps):
        s = plant.steps(s, v, 1)
        ts[k], xs[k] = s.t, s.load_pos[0] - s.pos[0]
    i = np.where((xs[:-1] < 0) & (xs[1:] >= 0))[0]
    tc = ts[i] - xs[i] * (ts[i + 1] - ts[i]) / (xs[i + 1] - xs[i])
    assert len(tc) >= 5
    return float(np.mean(np.diff(tc))), s


def test_fixed_pivot_period():
    """Quad held: a simple pendulum of length L. Finite-amplitude period
    T = 2 pi sqrt(L/g) (1 + th0^2/16 + 11 th0^4/3072); at th0 = 0.05 the correction is 1.6e-4, so
    we compare with it applied, to 1e-6 (RK4 at 1 ms: phase error ~(w dt)^4 ~ 2e-9)."""
    p = Plant(no_drag_params(), environment=Environment(), hold_quad=True)
    P = p.params
    th0 = 0.05
    T, _ = _swing_period(p, th0)
    T0 = 2 * math.pi * math.sqrt(P.cable_length / P.vehicle_gravity)
    Tc = T0 * (1 + th0 ** 2 / 16 + 11 * th0 ** 4 / 3072)
    print(f"fixed pivot: T={T:.6f} s, 2pi sqrt(L/g)={T0:.6f} s, error after amplitude correction "
          f"{(T - Tc) / Tc:.1e}")
    assert abs(T - Tc) / Tc < 1e-6
    assert abs(T - T0) / T0 < 5e-3


def test_free_quad_coupled_period():
    """Quad free to translate, attitude held, thrust = hover trim. Horizontal momentum
    M xq'' + m xp'' = 0, load xp'' = -g th (tension m g at first order), L th'' = xp'' - xq''
    => w^2 = g/L (1 + m/M), independent of where below the CM the cable is attached since the
    attitude is frozen. Within 5e-4 (the issue asks 0.5%; amplitude effect at th0=0.02 is 2.5e-5);
    the fixed-pivot value would be off by 4.7%."""
    p = Plant(no_drag_params(), environment=Environment(), hold_attitude=True)
    P = p.params
    T, s = _swing_period(p, 0.02)
    w2 = P.vehicle_gravity / P.cable_length * (1 + P.canister_mass / P.vehicle_mass)
    Tf = 2 * math.pi / math.sqrt(w2)
    print(f"coupled: T={T:.6f} s, analytic {Tf:.6f} s, error {(T - Tf) / Tf:.1e}")
    assert abs(T - Tf) / Tf < 5e-4
    # the CM does not move horizontally (no horizontal external force)
    M, m = P.vehicle_mass, P.canister_mass
    x_cm0 = m * P.cable_length * math.sin(0.02) / (M + m)
    assert abs((M * s.pos[0] + m * s.load_pos[0]) / (M + m) - x_cm0) < 1e-9


def test_hover_trim_is_an_equilibrium(seed_params):
    """10 s open loop from the trim: drift < 1 mm (measured: 0; the trim is exact to rounding)."""
    p = Plant(seed_params)
    s0, v = p.trim_hover(pos=(3.0, -2.0, 2.0), yaw=0.7)
    s = p.steps(s0, v, 10_000)
    assert np.max(np.abs(s.pos - s0.pos)) < 1e-3
    assert np.max(np.abs(s.load_pos - s0.load_pos)) < 1e-3
    assert np.max(np.abs(s.euler - s0.euler)) < 1e-6
    assert s.taut
    dx = p.derivatives(0.0, s0, v)
    assert np.max(np.abs(np.concatenate([dx.vel, dx.omega, dx.load_vel]))) < 1e-12
    assert np.max(np.abs(dx.rotor_speeds)) < 1e-9


def test_hover_trim_balances_weight(seed_params):
    """4 b Omega_H^2 = (M_q + m) g and V = K_E N Omega + R d Omega^2 / (K_M eta N) (ERRATA §2)."""
    P = seed_params
    p = Plant(P)
    s, v = p.trim_hover()
    om = s.rotor_speeds
    assert np.allclose(om, om[0])
    W = (P.vehicle_mass + P.canister_mass) * P.vehicle_gravity
    assert abs(4 * P.vehicle_thrust_factor * om[0] ** 2 - W) < 1e-12 * W
    # seed numbers: 1.1 kg -> Omega_H = sqrt(10.78 / (4 * 54.2e-6)) = 223.0 rad/s (ERRATA 14: the
    # seed's A_p implies 224); 1.0 kg alone: 212.6 rad/s
    assert abs(om[0] - 222.987) < 1e-3
    n, eta = P.motor_gear_ratio, P.motor_efficiency
    v_expect = (P.motor_ke * n * om[0]
                + P.motor_resistance * P.vehicle_drag_factor * om[0] ** 2 / (P.motor_km * eta * n))
    assert np.allclose(v, v_expect, rtol=1e-14, atol=0)
    assert abs(v_expect - 8.9005) < 1e-3
    # a full canister needs more: 1.6236 kg
    s_full, v_full = p.trim_hover(fill_volume=P.canister_volume)
    Wf = (P.vehicle_mass + P.canister_mass + P.water_density * P.canister_volume) * P.vehicle_gravity
    assert abs(4 * P.vehicle_thrust_factor * s_full.rotor_speeds[0] ** 2 - Wf) < 1e-12 * Wf
    assert p.outputs(s_full, v_full).tension == pytest.approx(
        (P.canister_mass + P.water_density * P.canister_volume) * P.vehicle_gravity, rel=1e-12)
