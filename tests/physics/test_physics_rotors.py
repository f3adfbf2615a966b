"""Rotor aerodynamics beyond U1 = b sum Omega^2 (each switch off in the seed) and the physical gyroscopic
inertia, each checked against its formula and pinned by a number (docs/physics.md, "Rotor aerodynamics").
Seed rotor: b = 54.2e-6 N s^2, R = 0.15 m (assumed: OS4's propellers), hover 223 rad/s."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from physics import Environment, FluidLaw, Plant, PlantParams, State, box_water, rotation_matrix

B, RADIUS, RHO_AIR = 54.2e-6, 0.15, 1.2
ARMS = np.array([[1, 0, 0], [0, -1, 0], [-1, 0, 0], [0, 1, 0]], dtype=float)   # motors 1..4 (ERRATA §1)
SPIN = np.array([1, -1, 1, -1], dtype=float)


def _plant(extra, water=(), wind=None, **kw):
    env = Environment(wind=wind or FluidLaw(), water=tuple(water))
    return Plant(PlantParams.from_dict(extra), env, **kw)


def _state(z=5.0, rotors=(223.0,) * 4, **kw):
    return State.make(pos=(0, 0, z), rotor_speeds=rotors, load_pos=(0, 0, z - 0.3), taut=False, **kw)


def _thrust_ratio(p, s):
    o = p.outputs(s)
    return o.rotor_thrusts / (B * s.rotor_speeds ** 2)


def cheeseman_bennett(z):
    return 1.0 / (1.0 - (RADIUS / (4.0 * max(z, RADIUS / 2))) ** 2)


ALONE = {"rotor": {"ground_effect": 1, "ground_model": 0}}      # each rotor alone (Cheeseman-Bennett)
QUAD = {"rotor": {"ground_effect": 1}}                          # the quadrotor's (the default model)


def sanchez_cuevas(z, arm=0.24, kb=2.0):
    """Sanchez-Cuevas, Heredia & Ollero (2017), eq. (4), written out here from the paper's terms: the
    rotor's own image, its two neighbours' at d (adjacent rotor axes, sqrt(2) l in the plus layout), the
    opposite rotor's at b = 2 l = sqrt(2) d and the body's fountain lift K_b at b."""
    z = max(z, RADIUS / 2)
    R, d, b = RADIUS, math.sqrt(2.0) * arm, 2.0 * arm
    return 1.0 / (1.0 - (R / (4 * z)) ** 2 - R ** 2 * z / math.sqrt(d ** 2 + 4 * z ** 2) ** 3
                  - R ** 2 / 2 * z / math.sqrt(2 * d ** 2 + 4 * z ** 2) ** 3
                  - 2 * R ** 2 * kb * z / math.sqrt(b ** 2 + 4 * z ** 2) ** 3)


def test_quadrotor_ground_effect_follows_sanchez_cuevas():
    """The default model: a level quad's rotors z above flat ground each lift b Omega^2 times eq. (4) of
    Sanchez-Cuevas et al. (2017): +22.3 % at z = R (0.15 m), +14.2 % at 1.67 R (the dip's 0.25 m),
    +11.5 % at 2 R, +2.7 % at 5 R (Cheeseman-Bennett for one rotor: +6.7, +2.3, +1.6, +0.25 %); held at
    R/2 below that. The numbers pin every coefficient: each of (R/4z)^2, the neighbours', the opposite
    rotor's and the body's term changed by 20 % moves one of them by more than 0.1 %."""
    p = _plant(QUAD)
    for z, expect in ((0.15, 1.22332), (0.25, 1.14156), (0.30, 1.11506), (0.75, 1.02730), (0.05, 1.52145)):
        assert sanchez_cuevas(z) == pytest.approx(expect, rel=2e-5)
        assert _thrust_ratio(p, _state(z)) == pytest.approx([sanchez_cuevas(z)] * 4, rel=1e-12)
        assert p.params.ground_effect_factor(z) == pytest.approx(sanchez_cuevas(z), rel=1e-12)
    for z in (0.15, 0.3, 0.75):       # more than each rotor alone, everywhere
        assert sanchez_cuevas(z) > cheeseman_bennett(z) * 1.015
    # K_b scales the body's fountain only; the arm sets the spacing
    assert _thrust_ratio(_plant({"rotor": {"ground_effect": 1, "ground_kb": 0.0}}), _state(0.3)) == \
        pytest.approx([sanchez_cuevas(0.3, kb=0.0)] * 4, rel=1e-12)
    assert _thrust_ratio(_plant({"rotor": {"ground_effect": 1}, "vehicle": {"arm_length": 0.4}}), _state(0.3)) == \
        pytest.approx([sanchez_cuevas(0.3, arm=0.4)] * 4, rel=1e-12)


def test_quadrotor_ground_effect_trims_the_dip_lower_throttle():
    """What the model changes where the quad dips the canister (rotors 0.25 m above the water): the hover
    trim's rotor speed drops by 1/sqrt(G), G = 1.1416 (Cheeseman-Bennett 1.0230): 6.4 % below the free
    air's instead of 1.1 %; and a trim in ground effect holds (0.6 m: 2 s open loop, within 1 um)."""
    pool = box_water(-10, 10, -10, 10, surface_z=0.0, bottom_z=-1.2)
    for extra, G in ((QUAD, sanchez_cuevas(0.25)), (ALONE, cheeseman_bennett(0.25))):
        p = _plant(extra, water=[pool])
        s, v = p.trim_hover(pos=(0, 0, 0.25))
        assert s.rotor_speeds[0] == pytest.approx(p.hover_speed() / math.sqrt(G), rel=1e-12)
        s, v = p.trim_hover(pos=(0, 0, 0.6))
        assert np.max(np.abs(p.steps(s, v, 2000).pos - s.pos)) < 1e-6
    assert 1 - 1 / math.sqrt(sanchez_cuevas(0.25)) == pytest.approx(0.0641, abs=1e-4)


def test_a_quadrotor_ground_effect_too_strong_for_its_geometry_is_refused():
    from physics import ConfigError
    with pytest.raises(ConfigError, match="rotor.ground_kb"):
        PlantParams.from_dict({"rotor": {"ground_effect": 1, "radius": 0.3, "ground_kb": 10.0}})
    PlantParams.from_dict({"rotor": {"ground_effect": 1, "ground_model": 0, "radius": 0.3, "ground_kb": 10.0}})


def test_ground_effect_follows_cheeseman_bennett():
    """``rotor.ground_model`` 0, each rotor alone: a level quad with its rotors z above flat ground has every
    rotor's thrust b Omega^2 / (1 - (R/4z)^2): +6.67 % at z = R (the landed height, 0.15 m), +1.59 % at
    2 R, 4/3 held below R/2; 1 with it off."""
    p = _plant(ALONE)
    for z, expect in ((0.15, 1.0666667), (0.30, 1.0158730), (0.05, 4 / 3), (0.6, 1.0039216), (20.0, 1.0000035)):
        assert cheeseman_bennett(z) == pytest.approx(expect, rel=1e-6)
        assert _thrust_ratio(p, _state(z)) == pytest.approx([cheeseman_bennett(z)] * 4, rel=1e-12)
    assert _thrust_ratio(_plant({}), _state(0.15)) == pytest.approx([1.0] * 4, rel=1e-15)


def test_water_surface_effect_below_the_hovering_quad():
    """Over water the rotors feel the surface, not the pool bottom: hovering 0.25 m above it (the seed's
    0.25 m cable dips the canister from there) the thrust is 2.3 % higher, more than the full canister's
    lift margin. trim_hover includes it: 2 s open loop from the trim stays within 1 um."""
    pool = box_water(-10, 10, -10, 10, surface_z=0.0, bottom_z=-1.2)
    p = _plant(ALONE, water=[pool])
    assert _thrust_ratio(p, _state(0.25)) == pytest.approx([cheeseman_bennett(0.25)] * 4, rel=1e-12)
    assert _thrust_ratio(_plant(QUAD, water=[pool]), _state(0.25)) == pytest.approx([sanchez_cuevas(0.25)] * 4,
                                                                                    rel=1e-12)
    assert cheeseman_bennett(0.25) == pytest.approx(1.0230, abs=1e-4)
    s, v = p.trim_hover(pos=(0, 0, 0.6))
    assert s.rotor_speeds[0] == pytest.approx(p.hover_speed() / math.sqrt(cheeseman_bennett(0.6)), rel=1e-12)
    s2 = p.steps(s, v, 2000)
    assert np.max(np.abs(s2.pos - s.pos)) < 1e-6


def test_ground_effect_of_a_tilted_quad_uses_each_rotors_height():
    """Rolled by 0.2 rad 0.2 m above the ground, the rotor on the low side is nearer to it and lifts more:
    each rotor's factor is that of its own hub height, z + e_z . (R r_k) (both models)."""
    s = _state(0.2, euler=(0.2, 0.0, 0.3))
    R = rotation_matrix(0.2, 0.0, 0.3)
    heights = 0.2 + (R @ (0.24 * ARMS.T))[2]
    assert _thrust_ratio(_plant(ALONE), s) == pytest.approx([cheeseman_bennett(z) for z in heights], rel=1e-12)
    assert _thrust_ratio(_plant(QUAD), s) == pytest.approx([sanchez_cuevas(z) for z in heights], rel=1e-12)
    assert heights[1] < 0.2 < heights[3]    # a positive roll lowers the right arm (motor 2)


def _bemt_ratio(v_climb, omega, solidity=0.1, lift_slope=5.73):
    """T / (b Omega^2) from blade-element and momentum theory solved numerically (brentq), the blade pitch
    chosen so that the static thrust is b Omega^2 (independent of the kernel's closed form)."""
    A = math.pi * RADIUS ** 2
    ct0 = B / (RHO_AIR * A * RADIUS ** 2)
    k = solidity * lift_slope / 4

    def ct_bem(th, lam):                      # blade element: C_T = k (th - lam)
        return k * (th - lam)
    lam_h = math.sqrt(ct0 / 2)
    th = brentq(lambda th: ct_bem(th, lam_h) - ct0, 0.0, 2.0)
    lam_c = max(v_climb / (omega * RADIUS), -lam_h)
    li = brentq(lambda li: 2 * li * (lam_c + li) - ct_bem(th, lam_c + li), 1e-9, 1.0)
    return ct_bem(th, lam_c + li) / ct0


def test_thrust_falls_in_a_climb_and_rises_in_the_thesis_updraft():
    """Fixed-pitch rotor at 223 rad/s: climbing at 1.5 m/s through still air the thrust is 9.4 % lower,
    hovering in the thesis wind's 2.47 m/s updraft (polar 45 deg, ERRATA 19) 12.4 % higher; descents
    beyond the hover induced velocity (4.0 m/s) are held at its value. Matches blade-element momentum
    theory solved numerically to 1e-9."""
    p = _plant({"rotor": {"inflow": 1}})
    om = 223.0
    for vz, expect in ((0.0, 1.0), (1.5, 0.906), (-0.5, 1.028), (-4.0, None), (-8.0, None)):
        r = _thrust_ratio(p, _state(vel=(0, 0, vz), rotors=(om,) * 4))
        assert r == pytest.approx([_bemt_ratio(vz, om)] * 4, rel=1e-9)
        if expect is not None:
            assert r[0] == pytest.approx(expect, abs=1e-3)
    r4, r8 = (_thrust_ratio(p, _state(vel=(0, 0, v), rotors=(om,) * 4))[0] for v in (-4.1, -8.0))
    assert r4 == r8
    wind = FluidLaw(speed=3.5, azimuth_deg=30.0, polar_deg=45.0)
    r = _thrust_ratio(_plant({"rotor": {"inflow": 1}}, wind=wind), _state(rotors=(om,) * 4))
    assert 3.5 * math.cos(math.radians(45)) == pytest.approx(2.475, abs=1e-3)
    assert r[0] == pytest.approx(_bemt_ratio(-3.5 * math.cos(math.radians(45)), om), rel=1e-9)
    assert r[0] == pytest.approx(1.124, abs=1e-3)


def test_roll_rate_damps_through_the_rotors_inflow():
    """Rolling at p = 2 rad/s the left rotor (motor 4, +y) climbs at p l = 0.48 m/s through the air and the
    right one descends: the thrust difference is a torque against the roll (rotor damping)."""
    p = _plant({"rotor": {"inflow": 1}})
    s = _state(omega=(2.0, 0.0, 0.0))
    r = _thrust_ratio(p, s)
    assert r[3] == pytest.approx(_bemt_ratio(2.0 * 0.24, 223.0), rel=1e-9)
    assert r[1] == pytest.approx(_bemt_ratio(-2.0 * 0.24, 223.0), rel=1e-9)
    T = p.outputs(s).rotor_thrusts
    assert 0.24 * (T[3] - T[1]) < -0.02         # U2 = l (T4 - T2) opposes p > 0


def test_pitch_rate_damps_through_the_rotors_inflow_as_much_as_roll():
    """Pitching at q = 2 rad/s (nose up) the front rotor (motor 1, +x) descends through the air at q l and
    lifts more, the rear one (motor 3) climbs and lifts less: U3 = l (T3 - T1) opposes q, with the same
    damping as the roll's (the rotors sit at the same arm). This is what lets the flown plant tolerate
    ~50 ms of sensor latency (tests/autopilot/test_control_margins.py): a pitch-rate term of the wrong
    sign takes it below 36 ms."""
    p = _plant({"rotor": {"inflow": 1}})
    sq = _state(omega=(0.0, 2.0, 0.0))
    r = _thrust_ratio(p, sq)
    assert r[0] == pytest.approx(_bemt_ratio(-2.0 * 0.24, 223.0), rel=1e-9)
    assert r[2] == pytest.approx(_bemt_ratio(2.0 * 0.24, 223.0), rel=1e-9)
    assert r[1] == pytest.approx(1.0, abs=1e-12) and r[3] == pytest.approx(1.0, abs=1e-12)
    Tq = p.outputs(sq).rotor_thrusts
    Tp = p.outputs(_state(omega=(2.0, 0.0, 0.0))).rotor_thrusts
    u3, u2 = 0.24 * (Tq[2] - Tq[0]), 0.24 * (Tp[3] - Tp[1])
    assert u3 < -0.02 and u3 == pytest.approx(u2, rel=1e-12)
    # the body's angular acceleration opposes the rate on both axes, equally (I_xx ~ I_yy)
    dq = p.derivatives(0.0, sq, p.trim_hover()[1]).omega
    dp = p.derivatives(0.0, _state(omega=(2.0, 0.0, 0.0)), p.trim_hover()[1]).omega
    assert dq[1] < 0.0 and dp[0] < 0.0 and dq[1] == pytest.approx(dp[0], rel=2e-3)


def test_rotor_drag_is_linear_in_the_in_plane_airspeed():
    """Rotor drag / blade flapping F = -k_rd sum(Omega) v_air in the rotor plane: with k_rd = 3.4e-4 and the
    hover's 4 x 223 rad/s a 2 m/s side wind pushes the level quad with 0.607 N (0.30 N per m/s) on top of
    the seed's quadratic air drag; an updraft along the rotor axis adds none."""
    k = 3.4e-4
    for wind, drag in ((FluidLaw(speed=2.0, azimuth_deg=90.0), np.array([0, 1.0, 0]) * 2.0 * k * 892.0),
                       (FluidLaw(speed=2.0, polar_deg=0.0), np.zeros(3))):
        on = _plant({"rotor": {"drag": k}}, wind=wind)
        off = _plant({}, wind=wind)
        s = _state()
        f_on, f_off = (pp.derivatives(0.0, s, np.zeros(4)).vel for pp in (on, off))
        assert (f_on - f_off) * 1.0 == pytest.approx(drag, abs=1e-12)
    assert 2.0 * k * 892.0 == pytest.approx(0.607, abs=1e-3)
    # tilted: only the part of the airspeed in the rotor plane, along the body's x and y
    on = _plant({"rotor": {"drag": k}}, wind=FluidLaw(speed=2.0, azimuth_deg=0.0))
    off = _plant({}, wind=FluidLaw(speed=2.0, azimuth_deg=0.0))
    s = _state(euler=(0.0, 0.3, 0.0))
    R = rotation_matrix(0.0, 0.3, 0.0)
    vb = R.T @ np.array([-2.0, 0, 0])              # air velocity relative to the quad, body frame
    expect = -k * 892.0 * (R @ np.array([vb[0], vb[1], 0.0]))
    assert on.derivatives(0.0, s, np.zeros(4)).vel - off.derivatives(0.0, s, np.zeros(4)).vel == \
        pytest.approx(expect, abs=1e-12)


def test_gyroscopic_inertia_from_the_physical_derivation():
    """The spinning parts' angular momentum per rad/s of propeller speed is J_P + s N J_M (motor at N Omega,
    s = -1 for the seed's spur gear: 6.664e-5 kg m^2; +1: 7.896e-5); J_TP = 1.0385e-4, the inertia the motor
    equation sees, is 56 % (32 %) larger. The gyroscopic torque J Omega_r [-q, p, 0] and the yaw reaction
    -J dOmega_r/dt use it; the seed's J_TP stays behind motor.gyro_inertia = 0."""
    seed = PlantParams.from_seed()
    phys = PlantParams.from_dict({"motor": {"gyro_inertia": 1}})
    same_dir = PlantParams.from_dict({"motor": {"gyro_inertia": 1, "gear_sign": 1}})
    assert phys.j_gyro == pytest.approx(6.664e-5, rel=1e-9)
    assert same_dir.j_gyro == pytest.approx(7.896e-5, rel=1e-9)
    assert seed.j_gyro == seed.j_tp == pytest.approx(1.0385e-4, rel=1e-4)
    assert seed.j_tp / phys.j_gyro == pytest.approx(1.558, abs=1e-3)
    assert seed.j_tp / same_dir.j_gyro == pytest.approx(1.315, abs=1e-3)
    rotors = np.array([260.0, 200.0, 260.0, 200.0])          # Omega_r = 120 rad/s
    w = np.array([0.8, -0.5, 0.0])
    V = np.array([phys.motor_steady_voltage(o) for o in rotors])
    I = np.array([phys.vehicle_ixx, phys.vehicle_iyy, phys.vehicle_izz])
    p = Plant(phys, environment=Environment())
    s = State.make(pos=(0, 0, 5), omega=w, rotor_speeds=rotors, load_pos=(0, 0, 4.7), taut=False)
    on = p.derivatives(0.0, s, V).omega
    p.set_option("gyro", False)
    off = p.derivatives(0.0, s, V).omega
    assert (on - off) * I == pytest.approx(-np.cross(w, phys.j_gyro * 120.0 * np.array([0, 0, 1.0])), rel=1e-12)
    # yaw reaction of spinning the CCW pair up
    s = State.make(pos=(0, 0, 5), rotor_speeds=(220.0,) * 4, load_pos=(0, 0, 4.7), taut=False)
    V = np.array([11.0, phys.motor_steady_voltage(220.0), 11.0, phys.motor_steady_voltage(220.0)])
    dx = p.derivatives(0.0, s, V)
    dom = dx.rotor_speeds
    assert dx.omega[2] * phys.vehicle_izz == pytest.approx(-phys.j_gyro * np.sum(SPIN * dom), rel=1e-12)
