"""Ditching: with ``contact.water_is_ground = 0`` the water no longer holds the quad up; its frame (closed
volume frame.volume, a slab frame.height tall at the hub and the four motor pods) floats or sinks with
buoyancy and drag, submerged propellers stall, and the integrator records the ditching. The seed's
contact (water as ground) latches it "landed" on the surface and records that as a ditching too."""
import math

import numpy as np
import pytest

from physics import Environment, Plant, PlantParams, State, box_water

POOL = box_water(-20, 20, -20, 20, surface_z=0.0, bottom_z=-10.0)
WET = {"contact": {"water_is_ground": 0}}
RHO, G = 987.0, 9.8


def _plant(extra=None):
    data = {**WET, **(extra or {})}
    return Plant(PlantParams.from_dict(data), Environment(water=(POOL,)))


def _canister_floating_beside(z_quad=0.0):
    """(load_pos) of the empty canister floating at its draft 15 cm from the quad, the cable slack."""
    return (0.15, 0.0, 0.05 - 0.02830)


def test_a_light_frame_floats_at_its_draft():
    """A 2 l frame (1 kg: half of it under water) settles level with its slab wet to M / (rho V) = 0.5066 of
    its 6 cm height: the CM 0.395 mm below the surface."""
    p = _plant({"frame": {"volume": 2e-3}, "air": {"quad_drag": 0.0}})
    P = p.params
    f = P.vehicle_mass / (RHO * P.frame_volume)
    z_expect = P.frame_height / 2 - f * P.frame_height
    assert f == pytest.approx(0.5066, abs=1e-4) and z_expect == pytest.approx(-0.000395, abs=1e-6)
    at = State.make(pos=(0, 0, z_expect), load_pos=_canister_floating_beside(), taut=False)
    assert abs(p.derivatives(0.0, at, np.zeros(4)).vel[2]) < 1e-12          # floats there
    o = p.outputs(at)
    assert o.frame_submerged_fraction == pytest.approx(f, rel=1e-12) and o.frame_in_water
    assert o.frame_buoyancy == pytest.approx(P.vehicle_mass * G, rel=1e-12)
    s = State.make(pos=(0, 0, 0.05), load_pos=_canister_floating_beside(), taut=False)
    s = p.steps(s, np.zeros(4), 4000)
    zs = []
    for _ in range(2000):                        # the small heave left (quadratic drag) averages out
        s = p.step(s, np.zeros(4))
        zs.append(s.pos[2])
    assert not s.taut and not s.landed and p.outputs(s).tilt < 1e-6
    assert np.mean(zs) == pytest.approx(z_expect, abs=1e-4)     # (+-20 % in the volume: 6 mm)
    ev = p.events()
    assert ev.ditched and 0.0 < ev.ditched_at < 0.2


def test_the_default_frame_sinks_at_its_drag_terminal_speed():
    """The default frame (0.4 l for 1 kg) is heavier than the water it displaces: it sinks at the speed
    where its drag area (C_d A = 0.04 m^2) balances its weight less buoyancy, 0.548 m/s (on a long slack
    cable, so that the floating canister does not hold it)."""
    p = _plant({"cable": {"length": 20.0}})
    P = p.params
    v_t = math.sqrt(2 * (P.vehicle_mass * G - RHO * G * P.frame_volume) / (RHO * P.frame_water_cda))
    assert v_t == pytest.approx(0.548, abs=1e-3)
    s = State.make(pos=(0, 0, 0.0), load_pos=_canister_floating_beside(), taut=False)
    s = p.steps(s, np.zeros(4), 4000)
    assert -s.vel[2] == pytest.approx(v_t, rel=2e-3)
    assert p.outputs(s).frame_submerged_fraction == pytest.approx(1.0, rel=1e-12) and p.events().ditched


def test_a_sunk_frame_drifts_downstream_with_the_current():
    """The thesis' 0.7 m/s current (azimuth 30 deg, where the water goes) on the default frame sinking
    through the pond: the water drags it downstream, at once (the drag 1/2 rho C_dA |u| u on the wet frame,
    0.0097 N at rest: 0.0097 m/s^2 on 1 kg) and within a second at the current's own velocity (the
    drag's time constant M / (rho C_dA |u|) is 72 ms), never upstream."""
    from physics import FluidLaw
    cur = FluidLaw(speed=0.7, azimuth_deg=30.0, polar_deg=90.0)
    p = Plant(PlantParams.from_dict({**WET, "cable": {"length": 20.0}}), Environment(current=cur, water=(POOL,)))
    P = p.params
    c = 0.7 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30))])
    s = State.make(pos=(0, 0, -0.5), load_pos=_canister_floating_beside(), taut=False)
    a = p.derivatives(0.0, s, np.zeros(4)).vel[:2]
    expect = 0.5 * RHO * P.frame_water_cda * 0.7 * c / P.vehicle_mass
    assert a == pytest.approx(expect, rel=1e-9) and float(a @ c) > 0.0
    s = p.steps(s, np.zeros(4), 1500)                     # 1.5 s: sunk 0.8 m further, still off the bottom
    assert s.pos[2] > -8.0 and s.vel[:2] == pytest.approx(c, abs=5e-3)
    assert float(s.pos[:2] @ c) > 0.7 * 0.7 * 1.0        # it went downstream, about the current's way


def test_submerged_propellers_stall_and_lift_nothing():
    """Under water a propeller makes no thrust and the water's torque c_w Omega (5e-3 N m s) brakes the
    motor to the speed where the motor torque balances it with its own drag: 67.9 rad/s at the hover's
    8.9 V instead of 223 (time constant J_TP / c_w = 21 ms)."""
    p = _plant({"cable": {"length": 20.0}})
    P = p.params
    s, v = p.trim_hover(pos=(0, 0, -1.0))
    s = s.replace(load_pos=_canister_floating_beside())
    s = p.steps(s, v, 300)
    n, eta, rm = P.motor_gear_ratio, P.motor_efficiency, P.motor_resistance
    a_lin = P.motor_ke * P.motor_km * eta * n * n / rm + P.rotor_water_drag
    b_v = P.motor_km * eta * n / rm * v[0]
    om = (-a_lin + math.sqrt(a_lin ** 2 + 4 * P.vehicle_drag_factor * b_v)) / (2 * P.vehicle_drag_factor)
    assert om == pytest.approx(67.9, abs=0.1)
    assert s.rotor_speeds == pytest.approx([om] * 4, rel=1e-3)
    assert p.outputs(s, v).rotor_thrusts == pytest.approx([0.0] * 4, abs=1e-12)


def test_water_is_not_ground_for_a_landing_quad():
    """Descending onto the water with the seed's snap contact but the water not counted as ground, the
    quad goes through the surface (no landed latch, the legs find nothing): it ditches. With the seed's
    water-as-ground it latches landed on the surface, and that is recorded as a ditching too."""
    start = State.make(pos=(0, 0, 0.3), vel=(0, 0, -0.5), load_pos=_canister_floating_beside(), taut=False)
    p = _plant()
    s = p.steps(start, np.zeros(4), 1000)
    assert not s.landed and s.pos[2] < -0.1 and p.events().ditched and p.events().touchdowns == 0
    seed = Plant(PlantParams.from_seed(), Environment(water=(POOL,)))
    s = seed.steps(start, np.zeros(4), 1000)
    assert s.landed and s.pos[2] == pytest.approx(seed.params.vehicle_leg_height, abs=1e-12)
    ev = seed.events()
    t_touch = (-0.5 + math.sqrt(0.25 + 2 * G * 0.15)) / G          # legs reach the surface after 0.131 s
    assert ev.ditched and ev.touchdowns == 1 and ev.ditched_at == pytest.approx(t_touch, abs=3e-3)


def test_floating_frame_rights_itself_through_its_motor_pods():
    """Floating level and rolled by 0.05 rad, the pods on the two sides sink and rise by l sin(phi): with
    each pod holding 1/10 of the volume in a 6 cm slab the righting moment is 2 rho g (V/10) l^2 sin(phi)
    cos(phi) / H = 0.185 N m (the hub, at the CM, adds none)."""
    p = _plant({"frame": {"volume": 2e-3}, "air": {"quad_drag": 0.0}})
    P = p.params
    f = P.vehicle_mass / (RHO * P.frame_volume)
    z = P.frame_height / 2 - f * P.frame_height
    phi = 0.05
    s = State.make(pos=(0, 0, z), euler=(phi, 0, 0), load_pos=_canister_floating_beside(), taut=False)
    l, H, Vp = P.vehicle_arm_length, P.frame_height, 0.1 * P.frame_volume
    expect = -2 * RHO * G * Vp * l * math.sin(phi) / H * l * math.cos(phi)
    assert expect == pytest.approx(-0.185, abs=1e-3)
    torque = p.derivatives(0.0, s, np.zeros(4)).omega[0] * P.vehicle_ixx
    assert torque == pytest.approx(expect, rel=1e-9)
