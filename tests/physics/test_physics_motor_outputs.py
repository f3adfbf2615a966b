"""Motor model (1.13), mixer forward map, gyroscopic and reaction torques, battery, plant outputs."""
import math

import numpy as np
import pytest

from physics import Environment, Plant, PlantParams, State, box_water, rotation_matrix

P0 = PlantParams.from_seed()
ARMS = np.array([[1, 0, 0], [0, -1, 0], [-1, 0, 0], [0, 1, 0]], float)  # 1 front, 2 right, 3 rear, 4 left
SPIN = np.array([1, -1, 1, -1], float)                                  # 1, 3 CCW seen from above (+z_B)


def _free_state(rotors, omega=(0, 0, 0), euler=(0, 0, 0)):
    """Quad at 10 m with the canister far away on a slack cable (no cable force)."""
    return State.make(pos=(0, 0, 10.0), euler=euler, omega=omega, rotor_speeds=rotors,
                      load_pos=(0, 0, 9.8), taut=False)


def test_motor_linearisation_matches_errata():
    """A_p = -K_E K_M eta N^2/(J_TP R) - 2 d Omega_H / J_TP = -22.7 1/s, B_p = K_M eta N/(J_TP R) = 508.8
    rad/s^2/V (ERRATA 13/14), from the plant's own derivative (central differences: exact for a
    quadratic in Omega and linear in V, up to rounding ~1e-7 relative)."""
    p = Plant(P0)
    s, v = p.trim_hover()
    om_h = s.rotor_speeds[0]
    h = 1e-3
    f = lambda st, V: p.derivatives(0.0, st, V).rotor_speeds[0]
    Ap = (f(s.replace(rotor_speeds=[om_h + h] * 4), v) - f(s.replace(rotor_speeds=[om_h - h] * 4), v)) / (2 * h)
    Bp = (f(s, v + 0.01) - f(s, v - 0.01)) / 0.02
    n, eta, R, jtp = P0.motor_gear_ratio, P0.motor_efficiency, P0.motor_resistance, P0.j_tp
    assert jtp == pytest.approx(1.04e-4, rel=2e-3)
    Ap_formula = -P0.motor_ke * P0.motor_km * eta * n ** 2 / (jtp * R) - 2 * P0.vehicle_drag_factor * om_h / jtp
    Bp_formula = P0.motor_km * eta * n / (jtp * R)
    assert Ap == pytest.approx(Ap_formula, rel=1e-6) and Ap == pytest.approx(-22.7, abs=0.1)
    # 508.8 in ERRATA 14 uses the rounded J_TP = 1.04e-4; the plant derives J_TP = J_P + eta N^2 J_M
    # = 1.0385e-4 from App. 5.6's J_P and J_M, hence B_p = 509.6 (0.15% apart)
    assert Bp == pytest.approx(Bp_formula, rel=1e-6) and Bp == pytest.approx(508.8, rel=2e-3)
    assert abs(f(s, v)) < 1e-9  # the trim voltage holds Omega_H (steady-state inverse)


def test_motor_step_response():
    """+0.2 V step from hover: first-order response with time constant 1/|A_p| = 44 ms (63.2% at tau,
    within 1% since the quadratic drag makes it only nearly linear); settles at the steady-state speed
    of the new voltage (1e-6 rad/s after 1 s = 23 time constants)."""
    p = Plant(P0, hold_quad=True)
    s, v = p.trim_hover()
    om0 = s.rotor_speeds[0]
    om_inf = P0.motor_steady_speed(v[0] + 0.2)
    tau = 1 / 22.71
    s1 = p.steps(s, v + 0.2, int(round(tau / p.dt)))
    frac = (s1.rotor_speeds[0] - om0) / (om_inf - om0)
    assert frac == pytest.approx(1 - math.exp(-round(tau / p.dt) * p.dt / tau), abs=0.01)
    s2 = p.steps(s, v + 0.2, 1000)
    assert s2.rotor_speeds == pytest.approx([om_inf] * 4, abs=1e-6)
    assert P0.motor_steady_voltage(om_inf) == pytest.approx(v[0] + 0.2, rel=1e-12)


def test_mixer_forward_map_from_geometry():
    """Body torques at rest equal sum r_k x (b Omega_k^2 z) - sum spin_k d Omega_k^2 z (rotor drag
    reacts against the spin), thrust b sum Omega_k^2 along z_B: the layout of ERRATA §1."""
    p = Plant(P0, environment=Environment())
    p.set_option("rotor_reaction", False)
    rotors = np.array([230.0, 205.0, 190.0, 240.0])
    s = _free_state(rotors, euler=(0.2, -0.1, 0.4))
    dx = p.derivatives(0.0, s, np.zeros(4))
    b, d, l = P0.vehicle_thrust_factor, P0.vehicle_drag_factor, P0.vehicle_arm_length
    tau = sum(np.cross(l * ARMS[k], [0, 0, b * rotors[k] ** 2]) for k in range(4))
    tau = tau + np.array([0, 0, -np.sum(SPIN * d * rotors ** 2)])
    I = np.array([P0.vehicle_ixx, P0.vehicle_iyy, P0.vehicle_izz])
    assert dx.omega * I == pytest.approx(tau, rel=1e-12, abs=1e-15)
    R = rotation_matrix(0.2, -0.1, 0.4)
    thrust = b * np.sum(rotors ** 2) * R[:, 2]
    air = -P0.air_quad_drag * 0  # at rest: no drag
    assert dx.vel * P0.vehicle_mass == pytest.approx(thrust + [0, 0, -P0.vehicle_mass * P0.vehicle_gravity] + air,
                                                     rel=1e-12)


def test_gyroscopic_torque_sign():
    """Rotor angular momentum h = J_TP sum spin_k Omega_k z_B; the body feels -w x h
    = J_TP Omega_r [-q, p, 0] (ERRATA §2 / 9). A roll rate with the CCW pair faster pitches the nose
    up: with p > 0 and Omega_r > 0 the torque is +y."""
    p = Plant(P0, environment=Environment())
    rotors = np.array([260.0, 200.0, 260.0, 200.0])   # Omega_r = 120 rad/s, U2 = U3 = 0
    w = np.array([0.8, -0.5, 0.0])
    s = _free_state(rotors, omega=w)
    V = np.array([P0.motor_steady_voltage(o) for o in rotors])  # steady: no rotor acceleration
    on = p.derivatives(0.0, s, V).omega
    p.set_option("gyro", False)
    off = p.derivatives(0.0, s, V).omega
    h = P0.j_tp * np.sum(SPIN * rotors) * np.array([0, 0, 1.0])
    I = np.array([P0.vehicle_ixx, P0.vehicle_iyy, P0.vehicle_izz])
    assert (on - off) * I == pytest.approx(-np.cross(w, h), rel=1e-12)
    assert (on - off)[1] > 0


def test_rotor_acceleration_yaw_reaction():
    """Spinning the CCW pair up at dOmega/dt yaws the body CW: torque -J_TP dOmega_r/dt about z."""
    p = Plant(P0, environment=Environment())
    rotors = np.full(4, 220.0)
    s = _free_state(rotors)
    V = np.array([11.0, P0.motor_steady_voltage(220.0), 11.0, P0.motor_steady_voltage(220.0)])
    dx = p.derivatives(0.0, s, V)
    dom = dx.rotor_speeds
    assert dom[0] > 1000 and abs(dom[1]) < 1e-9
    assert dx.omega[2] * P0.vehicle_izz == pytest.approx(-P0.j_tp * (dom[0] - dom[1] + dom[2] - dom[3]), rel=1e-12)


def test_outputs_at_hover_and_swing():
    p = Plant(P0)
    s, v = p.trim_hover(pos=(1.0, 2.0, 3.0))
    o = p.outputs(s, v)
    W_load = P0.canister_mass * P0.vehicle_gravity
    assert o.tension == pytest.approx(W_load, rel=1e-12)          # 0.98 N
    assert o.cable_angle == 0.0 and o.cable_length == pytest.approx(P0.cable_length, abs=1e-15)
    assert o.thrust == pytest.approx((P0.vehicle_mass + P0.canister_mass) * P0.vehicle_gravity, rel=1e-12)
    assert o.specific_force == pytest.approx([0, 0, P0.vehicle_gravity], abs=1e-12)  # accelerometer
    assert o.taut and not o.landed and not o.load_on_ground
    assert o.fill_ml == 0.0 and o.load_mass == P0.canister_mass
    assert math.isnan(o.water_surface) and o.ground_z == 0.0
    assert o.wind == pytest.approx([0, 0, 0]) and o.battery_soc == 1.0
    # battery: full 3S LiPo reads 12.6 V unloaded; under the hover load it sags by the pack resistance:
    # V (E0 - V) = R_int P, P = sum V_i I_i, I_i = (V_i - K_E N Omega) / R
    idle = p.outputs(s)
    assert idle.battery_voltage == pytest.approx(12.6, abs=1e-9)
    I = (v - P0.motor_ke * P0.motor_gear_ratio * s.rotor_speeds) / P0.motor_resistance
    Pw = float(np.sum(v * I))
    assert o.battery_voltage < idle.battery_voltage - 0.2
    assert o.battery_voltage * (12.6 - o.battery_voltage) == pytest.approx(
        P0.battery_internal_resistance * Pw, rel=1e-9)
    assert o.battery_current == pytest.approx(Pw / o.battery_voltage, rel=1e-12)
    # displaced load: cable angle from the vertical
    att = s.pos + [0, 0, -P0.cable_r_pen]
    s2 = s.replace(load_pos=att + P0.cable_length * np.array([0, math.sin(0.3), -math.cos(0.3)]))
    assert p.outputs(s2).cable_angle == pytest.approx(0.3, abs=1e-12)
    # after 60 s of hover the battery has drained: charge and energy drawn, lower voltage
    s3 = p.steps(s, v, 60_000)
    o3 = p.outputs(s3, v)
    assert o3.charge_drawn_mah == pytest.approx(o.battery_current * 60 / 3.6, rel=0.02)
    assert o3.energy_drawn_wh == pytest.approx(Pw * 60 / 3600, rel=0.02)
    assert o3.battery_soc < 1.0 and o3.battery_voltage < o.battery_voltage


def test_outputs_in_water():
    pool = box_water(-5, 5, -5, 5, surface_z=0.0, bottom_z=-1.0)
    p = Plant(P0, hold_quad=True, water=[pool])
    s = State.make(pos=(0, 0, 0.2), load_pos=(0, 0, 0.0), fill_volume=1e-4, taut=False)
    o = p.outputs(s)
    assert o.water_surface == 0.0 and o.ground_z == 0.0
    assert o.submerged_fraction == pytest.approx(0.5, rel=1e-12)
    assert o.buoyancy == pytest.approx(P0.water_density * P0.vehicle_gravity * P0.canister_volume / 2, rel=1e-12)
    assert o.fill_ml == pytest.approx(100.0) and o.load_mass == pytest.approx(0.1 + 0.0987)


def test_outputs_wind_is_the_environments_gusting_wind_at_the_states_time():
    """The wind the plant shows (the derivative's, written into its outputs) is the environment's
    law at the state's time, gusts and veer included; an environment replaced after the plant was
    built is asked directly."""
    from physics import FluidLaw
    from physics.environment import THESIS_WIND
    p = Plant(P0, Environment(wind=THESIS_WIND))
    s, v = p.trim_hover(pos=(1.0, 2.0, 3.0))
    for t in (0.0, 7.3, 41.25):
        o = p.outputs(s.replace(t=t), v)
        assert o.wind.tolist() == THESIS_WIND.velocity(t).tolist()
    assert p.outputs(s.replace(t=7.3), v).wind.tolist() != p.outputs(s.replace(t=41.25), v).wind.tolist()
    steady = FluidLaw(speed=2.0, azimuth_deg=90.0)
    p.environment = Environment(wind=steady)
    w = p.outputs(s, v).wind
    assert w.tolist() == steady.velocity(s.t).tolist() and math.hypot(*w) == pytest.approx(2.0)
