"""Landing contact. Compliant legs (contact.legs = 1): four feet r_f = 0.2 m out under the arms, h = 0.15 m
below the CM, each a spring-damper (2000 N/m, 13 N s/m) with Coulomb friction; arm ends and a top point
catch a quad that tips. It bounces, tips over beyond its static angle, latches at rest exactly, and the
integrator records each landing's touchdown speed and peak leg load (hard landing above 1.5 m/s or
150 N). The seed's contact snaps the quad level; it records the impact's speed and equivalent peak."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from physics import Environment, FluidLaw, Plant, PlantParams, State

LEGS = {"contact": {"legs": 1, "water_is_ground": 0}, "air": {"quad_drag": 0.0}}
K, C, M, G, H = 2000.0, 13.0, 1.0, 9.8, 0.15


def _legs(extra=None, wind=None):
    data = {k: dict(v) for k, v in LEGS.items()}
    for sec, body in (extra or {}).items():
        data.setdefault(sec, {}).update(body)
    return Plant(PlantParams.from_dict(data), Environment(wind=wind or FluidLaw()))


def _falling(v_td, height=0.002, **kw):
    """Level quad whose feet are ``height`` above the ground, falling so that they touch at ``v_td``;
    motors off; the canister on the ground beside it on a slack cable."""
    v0 = math.sqrt(v_td ** 2 - 2 * G * height)
    return State.make(pos=(0, 0, H + height), vel=(0, 0, -v0), load_pos=(-0.2, 0, 0.05), taut=False, **kw)


def _bounce_ode(v_td):
    """Independent 1-DOF model of the same landing: M z'' = -M g + max(0, 4 k d + 4 c d'), d the feet's
    penetration (the ground never pulls), until the feet are out of the ground. Returns (largest upward
    speed, peak force)."""
    def f(t, y):
        d, dd = -y[0], -y[1]
        fn = max(0.0, 4 * K * d + 4 * C * dd) if d > 0 else 0.0
        return [y[1], -G + fn / M]

    def leave(t, y):
        return y[0] if t > 1e-4 else -1.0
    leave.terminal, leave.direction = True, 1
    sol = solve_ivp(f, (0, 0.5), [0.0, -v_td], events=leave, rtol=1e-10, atol=1e-12, max_step=1e-5)
    peak = max(max(0.0, 4 * K * (-z) + 4 * C * (-vz)) for z, vz in sol.y.T)
    return float(np.max(sol.y[1])), peak


def test_feet_sag_under_the_weight_and_latch_at_rest():
    """At rest each foot carries M g / 4: the quad settles 1.225 mm lower than its leg height, latches
    as landed (within 20 um of that) and reads its weight as leg load."""
    p = _legs()
    P = p.params
    assert P.leg_rest_sag == pytest.approx(M * G / (4 * K), rel=1e-12) == pytest.approx(1.225e-3, rel=1e-3)
    s = p.steps(State.make(pos=(0, 0, H + 1e-3), load_pos=(-0.2, 0, 0.05), taut=False), np.zeros(4), 1500)
    assert s.landed
    assert s.pos[2] == pytest.approx(H - P.leg_rest_sag, abs=2e-5)
    assert p.outputs(s).leg_load == pytest.approx(M * G, rel=1e-9)
    assert p.on_ground().pos[2] == pytest.approx(H - P.leg_rest_sag, rel=1e-12)


@pytest.mark.parametrize("v_td", [0.5, 1.0])
def test_touchdown_bounces_like_the_spring_damper(v_td):
    """A level touchdown at v bounces: the rebound speed (0.43 of 1 m/s, 0.41 of 0.5 m/s: gravity acts during
    the contact) and the peak leg load match the independent contact ODE within 2 % (RK4 across the
    contact's onset inside a step); the registers keep the touchdown speed and the peak, and the landing
    is not hard."""
    p = _legs()
    s = _falling(v_td)
    up, peak = 0.0, 0.0
    for _ in range(120):
        s = p.step(s, np.zeros(4))
        up = max(up, s.vel[2])
        peak = max(peak, p.outputs(s).leg_load)
    rebound, f_peak = _bounce_ode(v_td)
    print(f"v_td {v_td}: rebound {up:.4f} m/s (ODE {rebound:.4f}), peak load {peak:.1f} N (ODE {f_peak:.1f})")
    assert rebound / v_td == pytest.approx({0.5: 0.41, 1.0: 0.43}[v_td], abs=0.01)
    assert up == pytest.approx(rebound, rel=0.02)
    assert peak == pytest.approx(f_peak, rel=0.02)
    ev = p.events()
    assert ev.touchdowns == 1 and ev.touchdown_speed == pytest.approx(v_td, rel=5e-3)   # (start of the step)
    assert ev.peak_leg_load == peak and not ev.hard_landing


def test_bounces_belong_to_one_landing_and_hard_landings_are_flagged():
    """Dropped from 10 cm at 1.5 m/s (touching at 2.05 m/s): it bounces several times, all one landing
    whose speed (above 1.5 m/s) makes it hard; a 1 m/s landing is soft, but the same 1 m/s on 30 times
    stiffer legs exceeds the 150 N load limit (integrated at 0.2 ms for them)."""
    p = _legs()
    v_td = math.sqrt(1.5 ** 2 + 2 * G * 0.1)
    s = State.make(pos=(0, 0, H + 0.1), vel=(0, 0, -1.5), load_pos=(-0.2, 0, 0.05), taut=False)
    s = p.steps(s, np.zeros(4), 2000)
    ev = p.events()
    assert s.landed and ev.touchdowns == 1
    assert ev.touchdown_speed == pytest.approx(v_td, rel=2e-3) and ev.hard_landing
    soft = _legs()
    soft.steps(_falling(1.0), np.zeros(4), 1000)
    assert not soft.events().hard_landing
    stiff = _legs({"contact": {"leg_stiffness": 60000.0}, "integration": {"dt": 2e-4}})
    stiff.steps(_falling(1.0), np.zeros(4), 5000)
    assert stiff.events().peak_leg_load > 150.0 and stiff.events().hard_landing


@pytest.mark.parametrize("v_td, hard", [(1.4, False), (1.6, True)])
def test_hard_landing_speed_threshold(v_td, hard):
    """A landing is hard above contact.hard_landing_speed = 1.5 m/s: 1.4 m/s is not, 1.6 m/s is (the
    peak load, ~130 N, stays below the 150 N limit)."""
    p = _legs()
    p.steps(_falling(v_td), np.zeros(4), 1000)
    ev = p.events()
    assert ev.peak_leg_load < 150.0 and ev.hard_landing == hard


def test_seed_contact_records_the_snap():
    """The seed's contact snaps the quad level onto the ground; the registers keep the impact speed and
    the peak the documented legs would have felt, v sqrt(4 k M) (126 N at 1.41 m/s)."""
    p = Plant(PlantParams.from_dict({"air": {"quad_drag": 0.0}}), Environment())
    s = State.make(pos=(0, 0, 0.2), vel=(0, 0, -1.0), load_pos=(-0.2, 0, 0.051), taut=False)
    s = p.steps(s, np.zeros(4), 200)
    ev = p.events()
    t_contact = (-1.0 + math.sqrt(1.0 + 2 * G * 0.05)) / G       # the feet reach the ground...
    v_td = 1.0 + G * math.ceil(t_contact / p.dt) * p.dt          # ... and the snap is at that step's end
    assert s.landed and ev.touchdowns == 1
    assert ev.touchdown_speed == pytest.approx(v_td, rel=1e-9)
    assert ev.peak_leg_load == pytest.approx(v_td * math.sqrt(4 * K * M), rel=1e-9)
    assert ev.peak_leg_load == pytest.approx(126.2, abs=0.5)


def _on_two_feet(P, beta):
    """At rest, tilted by ``beta`` about the edge through feet 1 (front) and 4 (left), both on the ground."""
    e = np.array([-1.0, 1.0, 0.0]) / math.sqrt(2)       # the edge's direction
    c, s_ = math.cos(beta), math.sin(beta)
    Kx = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    R = np.eye(3) + s_ * Kx + (1 - c) * Kx @ Kx
    foot1 = np.array([P.contact_leg_spread, 0, -P.vehicle_leg_height])
    pos = -(R @ foot1) + [0, 0, -2e-4]                  # feet 1 and 4 just pressed into the ground
    phi, theta, psi = math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]), math.atan2(R[1, 0], R[0, 0])
    att = pos + R @ [0, 0, -P.cable_r_pen]
    return State.make(pos=pos, euler=(phi, theta, psi), load_pos=(att[0], att[1], P.canister_radius), taut=False)


def test_quad_falls_over_beyond_its_static_tip_angle():
    """Standing on two neighbouring feet, the quad falls back onto four below its tip angle
    atan((r_f / sqrt 2) / h) = 43.3 deg, where its CM is over the feet's edge, and over beyond it."""
    p = _legs()
    P = p.params
    assert math.degrees(P.tip_angle) == pytest.approx(43.31, abs=0.01)
    for beta, tips in ((P.tip_angle - math.radians(3), False), (P.tip_angle + math.radians(3), True)):
        p = _legs()
        s = p.steps(_on_two_feet(P, beta), np.zeros(4), 3000)
        o = p.outputs(s)
        assert o.tipped_over == tips, math.degrees(o.tilt)
        assert (o.tilt > math.radians(60)) == tips
        assert s.landed


def test_sideways_touchdown_tips_over_above_a_speed():
    """Touching down rolled 30 deg towards its motion (feet on the low side first), at 0.5 m/s down:
    at 1 m/s sideways the quad rights itself, at 2 m/s it goes over; the landed quad reports tipped_over
    (the vehicle's crash)."""
    for vh, tips in ((1.0, False), (2.0, True)):
        p = _legs()
        phi = -math.radians(30)
        s = State.make(pos=(0, 0, 0.2118), euler=(phi, 0, 0), vel=(0, vh, -0.5), load_pos=(0, 0.3, 0.051),
                       taut=False)
        s = p.steps(s, np.zeros(4), 4000)
        assert p.outputs(s).tipped_over == tips
        assert s.landed


def test_rest_is_exact_in_the_wind():
    """Landed in a 3 m/s wind, 20 s: the latch holds (the drag is inside the friction cone), nothing
    creeps (1e-9 m), no energy appears."""
    p = _legs(wind=FluidLaw(speed=3.0, azimuth_deg=40.0))
    s0 = p.on_ground()
    s = p.steps(s0, np.zeros(4), 500)
    assert s.landed
    for _ in range(20):
        s = p.steps(s, np.zeros(4), 1000)
        assert np.max(np.abs(s.pos - s0.pos)) < 1e-9 and np.max(np.abs(s.vel)) == 0.0
        assert p.energy(s) <= p.energy(s0) + 1e-9
    assert s.landed and s.load_resting


def test_take_off_releases_the_latch():
    """With the thrust above the weight the latch releases and the quad climbs; the feet's stored
    compression adds at most 0.1 m/s as it leaves."""
    p = _legs()
    P = p.params
    s = p.on_ground()
    v = np.full(4, P.motor_steady_voltage(p.hover_speed() * 1.05))
    vz = []
    for _ in range(600):
        s = p.step(s, v)
        vz.append(s.vel[2])
    assert not s.landed and s.pos[2] > H + 0.02
    a = 4 * P.vehicle_thrust_factor * (p.hover_speed() * 1.05) ** 2 / 1.0 - (M + 0.1) * G
    assert max(vz[:100]) < 0.1 + a * 0.1
