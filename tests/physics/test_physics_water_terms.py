"""The canister's water terms pinned by numbers (seed canister: r = 5 cm, 0.1 kg shell, 523.6 ml inside,
rho = 987 kg/m^3, C_d = 0.4): quadratic drag (0.76 N at 0.7 m/s), the wetted areas, the added mass through
the heave and submerged-swing frequencies, the current's direction and the jerk with the added mass.
Buoyancy, draft and fill rate are pinned in test_physics_water.py.

Each expectation is computed here from its formula; each fails if its coefficient in physics/dynamics.py or
physics/canister.py changes by +-20 % or flips sign (checked by mutating the kernel: docs/physics.md,
"Mutation check")."""
import math

import numpy as np
import pytest

from physics import Environment, FluidLaw, Plant, PlantParams, State, box_water
from physics_helpers import draft_for, period

POOL = box_water(-50, 50, -50, 50, surface_z=0.0, bottom_z=-5.0)
RHO, G, R, CD = 987.0, 9.8, 0.05, 0.4
V = 4 / 3 * math.pi * R ** 3          # 523.6 ml
M_FULL = 0.1 + RHO * V                # 0.6168 kg: the shell and its fill
M_ADD = 0.5 * RHO * V                 # 0.2584 kg: half the displaced water


def _still(params=None, current=None, hold=True, **kw):
    env = Environment(current=current or FluidLaw(), water=(POOL,))
    return Plant(params or PlantParams.from_seed(), env, hold_quad=hold, **kw)


def test_drag_is_quadratic_with_0p76_newton_at_0p7_metres_per_second():
    """Fully submerged canister at rest in a 0.7 m/s current along +x: the water pushes with
    1/2 C_d rho pi r^2 u^2 = 0.7597 N; its acceleration is that over the shell, fill and added mass
    (the pull is along the current, never against it). Half the current, a quarter of the force."""
    F07 = 0.5 * CD * RHO * math.pi * R ** 2 * 0.7 ** 2
    assert F07 == pytest.approx(0.7597, abs=1e-4)
    for u, F in ((0.7, F07), (0.35, F07 / 4), (-0.7, -F07)):
        az = 0.0 if u > 0 else 180.0
        p = _still(current=FluidLaw(speed=abs(u), azimuth_deg=az))
        s = State.make(pos=(0, 0, -1.0), load_pos=(0, 0, -1.25), fill_volume=V, taut=False)
        a = p.derivatives(0.0, s, np.zeros(4)).load_vel
        assert a[0] * (M_FULL + M_ADD) == pytest.approx(F, rel=1e-9)
        assert abs(a[1]) < 1e-12


def test_wetted_areas_of_a_half_submerged_canister():
    """Half submerged (bottom 5 cm deep): horizontally the half disc pi r^2 / 2 is wet (0.38 N in 0.7 m/s),
    vertically the whole waterline disc pi r^2; the dry half feels air drag only (off here)."""
    P = PlantParams.from_dict({"air": {"load_cd": 0.0}})
    p = _still(P, current=FluidLaw(speed=0.7, azimuth_deg=90.0, polar_deg=60.0))
    s = State.make(pos=(0, 0, 0.2), load_pos=(0, 0, 0.0), taut=False)
    m = 0.1 + 0.5 * RHO * V / 2                       # shell + added mass of the wet half
    a = p.derivatives(0.0, s, np.zeros(4)).load_vel
    u = 0.7 * np.array([0.0, math.sin(math.radians(60)), math.cos(math.radians(60))])
    k = 0.5 * CD * RHO * 0.7
    assert a[1] * m == pytest.approx(k * (math.pi * R ** 2 / 2) * u[1], rel=1e-9)
    buoy = RHO * G * V / 2
    assert a[2] * m == pytest.approx(buoy - 0.1 * G + k * math.pi * R ** 2 * u[2], rel=1e-9)
    assert k * (math.pi * R ** 2 / 2) * 0.7 == pytest.approx(0.38, abs=0.005)


def test_full_canister_sinks_at_its_drag_terminal_speed():
    """A full canister on a slack cable sinks in still water at the speed where the vertical drag
    balances its weight less its buoyancy (the shell's 0.98 N): sqrt(0.98 / (1/2 C_d rho pi r^2))
    = 0.795 m/s. The added mass sets only how fast it gets there."""
    v_t = math.sqrt(0.1 * G / (0.5 * CD * RHO * math.pi * R ** 2))
    assert v_t == pytest.approx(0.795, abs=1e-3)
    p = _still(PlantParams.from_dict({"cable": {"length": 20.0}}))     # a long slack cable
    s = State.make(pos=(0, 0, 10.0), load_pos=(0, 0, -0.2), fill_volume=V, taut=False)
    s = p.steps(s, np.zeros(4), 4000)
    assert s.load_pos[2] > POOL.bottom_z + 1.0 and not s.taut
    assert -s.load_vel[2] == pytest.approx(v_t, rel=1e-3)


def test_added_mass_sets_the_heave_frequency():
    """The empty canister floats at its 28.3 mm draft; released 0.2 mm low (drag off) it heaves at
    w^2 = rho g A_wp / (m + 1/2 rho V_sub) with A_wp = pi (2 r h - h^2) the waterline area:
    w = 20.25 rad/s (24.8 without the added mass). The smallest inlet keeps the fill below 0.3 ml."""
    P = PlantParams.from_dict({"canister": {"water_cd": 0.0, "inlet_diameter": 0.0005}, "air": {"load_cd": 0.0}})
    p = _still(P)
    h0 = draft_for(0.1, RHO, R)
    A_wp = math.pi * (2 * R * h0 - h0 ** 2)
    w_expect = math.sqrt(RHO * G * A_wp / (0.1 + 0.5 * 0.1))   # V_sub = m / rho
    assert w_expect == pytest.approx(20.25, abs=0.01)
    s = State.make(pos=(0, 0, 0.25), load_pos=(0, 0, R - h0 - 2e-4), taut=False)
    T, z = period(p, s, lambda st: st.load_pos[2] - (R - h0), 3000)
    assert 2 * math.pi / T == pytest.approx(w_expect, rel=5e-3)


def test_added_mass_sets_the_submerged_swing_frequency():
    """A full canister hanging 0.25 m below a fixed pivot under water swings (drag off) like a
    pendulum whose restoring force is its net weight (m - rho V) g = 0.98 N and whose inertia
    includes the added mass: w^2 = 0.98 / ((0.617 + 0.258) 0.25), w = 2.116 rad/s (2.52 without it;
    6.26 in air)."""
    P = PlantParams.from_dict({"canister": {"water_cd": 0.0}})
    p = _still(P)
    w_expect = math.sqrt(0.1 * G / ((M_FULL + M_ADD) * 0.25))
    assert w_expect == pytest.approx(2.116, abs=1e-3)
    th = 0.05
    att = np.array([0, 0, -1.0 - 0.05])
    s = State.make(pos=(0, 0, -1.0), load_pos=att + 0.25 * np.array([math.sin(th), 0, -math.cos(th)]),
                   fill_volume=V, taut=True)
    T, _ = period(p, s, lambda st: st.load_pos[0], 12_000)
    w_amp = w_expect / (1 + th ** 2 / 16)          # finite-amplitude correction
    assert 2 * math.pi / T == pytest.approx(w_amp, rel=5e-3)


def test_hanging_canister_leans_downstream_37p8_degrees():
    """The thesis current (0.7 m/s towards azimuth 30 deg, horizontal) on the full canister hanging
    from a held quad: at rest the cable leans downstream by atan(drag / net weight) = atan(0.7597 / 0.98)
    = 37.8 deg, and the canister sits towards azimuth 30 deg (East towards North) of the attachment."""
    lean = math.degrees(math.atan(0.5 * CD * RHO * math.pi * R ** 2 * 0.49 / (0.1 * G)))
    assert lean == pytest.approx(37.8, abs=0.05)
    p = _still(current=FluidLaw(speed=0.7, azimuth_deg=30.0, polar_deg=90.0))
    s = State.make(pos=(0, 0, -0.6), load_pos=(0, 0, -0.9), fill_volume=V, taut=True)
    s = p.steps(s, np.zeros(4), 30_000)
    o = p.outputs(s)
    assert o.taut and o.submerged_fraction == 1.0
    assert math.degrees(o.cable_angle) == pytest.approx(lean, abs=0.05)
    d = s.load_pos - (s.pos + [0, 0, -0.05])
    assert math.degrees(math.atan2(d[1], d[0])) == pytest.approx(30.0, abs=0.05)


def test_jerk_uses_the_added_mass():
    """Quad free (attitude held), motors off, under water with the empty canister 1 m/s away from it on a
    slack cable, 0.1 um short of taut. The snap's impulse is v / (1/M + 1/(m + 1/2 rho V)) = 0.264 N s:
    the quad's velocity jumps by that over M (1 kg) on top of the gravity the step adds (drag off; the
    water is not ground and the frame has no volume, so the submerged quad feels nothing of it)."""
    P = PlantParams.from_dict({"canister": {"water_cd": 0.0}, "air": {"quad_drag": 0.0},
                               "contact": {"water_is_ground": 0}, "frame": {"volume": 0.0, "water_cda": 0.0}})
    p = _still(P, hold=False, hold_attitude=True)
    m_eff = 0.1 + M_ADD
    J = 1.0 / (1.0 / 1.0 + 1.0 / m_eff)
    assert J == pytest.approx(0.2638, abs=1e-4)
    att = np.array([0, 0, -1.0 - 0.05])
    s = State.make(pos=(0, 0, -1.0), load_pos=att + [0, 0, -(0.25 - 1e-7)], load_vel=(0, 0, -1.0), taut=False)
    nxt = p.step(s, np.zeros(4))
    assert p.events().snatches == 1
    dv = nxt.vel[2] - s.vel[2] + G * p.dt          # the jump beyond free fall
    assert dv == pytest.approx(-J / 1.0, rel=1e-4)
    assert p.events().snatch_impulse == pytest.approx(J, rel=1e-4)
    assert not nxt.taut         # the buoyant canister comes back at once: the cable is slack again
