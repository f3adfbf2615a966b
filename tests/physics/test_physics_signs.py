"""Every sign of the plant's kernel, pinned by what the plant does (issue 31: signs no test pinned): the
derivatives at arbitrary states of the plant the emulator flies (every realistic term on) against the
equations of docs/physics.md written out here independently (rotor thrusts with ground effect and inflow,
rotor drag, air drag, the gyroscopic and reaction torques, the elastic cable, Euler's equations and
kinematics, the motors and the battery), the canister in water and on the ground, the quad's feet and its
frame in water, a bank's push, the slack -> taut snap and the touchdown registers, the integrator's
exactness, and the hover trims' equilibrium. Derivative-level checks and flights of a few steps, so that
they also serve as the fast battery of ``tests/physics/sign_sweep.py`` in pure Python; the seed's path
is ``test_physics_seed_model.py`` (the thesis' generalised model, independently derived)."""
import math

import numpy as np
import pytest

from physics import Environment, FluidLaw, Plant, PlantParams, State, box_water, rotation_matrix
from physics_helpers import cap_volume

FLOWN = {"motor": {"gyro_inertia": 1}, "rotor": {"ground_effect": 1, "inflow": 1, "drag": 3.4e-4},
         "cable": {"elastic": 1}, "contact": {"legs": 1, "water_is_ground": 0}}
ARMS = np.array([[1, 0, 0], [0, -1, 0], [-1, 0, 0], [0, 1, 0]], dtype=float)   # motors 1..4 (ERRATA §1)
SPIN = np.array([1.0, -1.0, 1.0, -1.0])                                         # 1, 3 CCW seen from above
WIND = FluidLaw(speed=2.0, azimuth_deg=40.0, polar_deg=70.0)


def _plant(extra=FLOWN, **env):
    return Plant(PlantParams.from_dict(extra), Environment(**env))


def _ocv(soc, cells):
    s = [0.0, 0.05, 0.10, 0.20, 0.40, 0.60, 0.80, 0.90, 1.00]
    v = [3.27, 3.61, 3.69, 3.73, 3.80, 3.87, 3.99, 4.07, 4.20]
    return cells * float(np.interp(soc, s, v))


def _ground_factor(P, z):
    """Sanchez-Cuevas et al. (2017) eq. (4) at the hub height z (held at R/2), written out here."""
    R, d = P.rotor_radius, math.sqrt(2.0) * P.vehicle_arm_length
    z = max(z, R / 2)
    b, kb = math.sqrt(2.0) * d, P.rotor_ground_kb
    return 1.0 / (1.0 - (R / (4 * z)) ** 2 - R * R * z / (d * d + 4 * z * z) ** 1.5
                  - R * R / 2 * z / (2 * d * d + 4 * z * z) ** 1.5 - 2 * kb * R * R * z / (b * b + 4 * z * z) ** 1.5)


def _inflow_factor(P, v_axial, omega):
    """T / (b Omega^2) of blade-element momentum theory (docs/physics.md), written out here: C_T =
    k (th - lam_c - lam_i) = 2 lam_i (lam_c + lam_i), the inflow held at -lam_h below it, never negative."""
    k, th = P.rotor_inflow_constants

    def ct(lc):
        li = (-(2 * lc + k) + math.sqrt((2 * lc + k) ** 2 + 8 * k * (th - lc))) / 4
        return max(k * (th - lc - li), 0.0)
    ct0 = ct(0.0)
    lam = max(v_axial / (omega * P.rotor_radius), -math.sqrt(ct0 / 2))
    return ct(lam) / ct0


def _expected_free_flight(P, s, V, wind):
    """(quad acceleration, body angular acceleration, canister acceleration, rotor accelerations, rotor
    thrusts) of a quad in free flight far above the ground (no contact, no water), from the equations of
    docs/physics.md written out independently of physics/."""
    g, M = P.vehicle_gravity, P.vehicle_mass
    R = rotation_matrix(*s.euler)
    om = np.asarray(s.rotor_speeds, float)
    w = np.asarray(s.omega, float)
    v = np.asarray(s.vel, float)
    # battery and motors
    e0 = _ocv(1.0 - s.charge_drawn / (P.battery_capacity_mah * 3.6), P.battery_cells)
    ke, km, eta, n, rm = P.motor_ke, P.motor_km, P.motor_efficiency, P.motor_gear_ratio, P.motor_resistance
    vi = np.clip(V, 0.0, e0)
    im = (vi - ke * n * om) / rm
    pwr = float(np.sum(np.where(im > 0, vi * im, 0.0)))
    vbus = 0.5 * (e0 + math.sqrt(e0 * e0 - 4.0 * P.battery_internal_resistance * pwr))
    vi = np.clip(V, 0.0, vbus)
    torque = -(ke * km * eta * n * n / rm) * om - P.vehicle_drag_factor * om ** 2 + (km * eta * n / rm) * vi
    dom = torque / P.j_tp
    # rotor thrusts: b Omega^2, ground effect at each hub's height, inflow at each rotor's axial speed
    b, l = P.vehicle_thrust_factor, P.vehicle_arm_length
    air_rel = v - wind                                   # the body's velocity through the air
    T = b * om ** 2
    for k in range(4):
        rk = l * ARMS[k]
        z_hub = s.pos[2] + (R @ rk)[2]
        T[k] *= _ground_factor(P, z_hub - P.contact_ground_z)
        v_axial = (R.T @ air_rel)[2] + np.cross(w, rk)[2]
        T[k] *= _inflow_factor(P, v_axial, om[k])
    U1 = T.sum()
    U2, U3 = l * (T[3] - T[1]), l * (T[2] - T[0])
    U4 = P.vehicle_drag_factor * float(np.dot(-SPIN, om ** 2))
    # forces on the quad: thrust, weight, quadratic air drag, rotor drag (in the rotor plane)
    F = U1 * R[:, 2] - M * g * np.array([0, 0, 1.0])
    a_rel = wind - v
    F += P.air_quad_drag * np.linalg.norm(a_rel) * a_rel
    vb = R.T @ (v - wind)
    F -= P.rotor_drag * om.sum() * (R @ np.array([vb[0], vb[1], 0.0]))
    # torques: Euler, the rotors' gyroscopic term and acceleration reaction, the inputs
    I = np.array([P.vehicle_ixx, P.vehicle_iyy, P.vehicle_izz])
    J = P.j_gyro
    omr = float(np.dot(SPIN, om))
    domr = float(np.dot(SPIN, dom))
    tq = -np.cross(w, I * w) + J * omr * np.array([-w[1], w[0], 0.0]) + np.array([U2, U3, U4])
    tq[2] -= J * domr
    # the elastic cable and the canister's air drag
    sB = np.array([0.0, 0.0, -P.cable_r_pen])
    att = s.pos + R @ sB
    vatt = v + R @ np.cross(w, sB)
    d = np.asarray(s.load_pos) - att
    dist = np.linalg.norm(d)
    nvec = d / dist
    Tc = max(0.0, P.cable_stiffness * (dist - P.cable_length) + P.cable_damping * float(np.dot(nvec, s.load_vel - vatt)))
    F += Tc * nvec
    tq += Tc * np.cross(sB, R.T @ nvec)
    m = P.canister_mass
    lw = wind - np.asarray(s.load_vel)
    Fl = -m * g * np.array([0, 0, 1.0]) - Tc * nvec
    Fl += 0.5 * P.air_load_cd * P.air_density * math.pi * P.canister_radius ** 2 * np.linalg.norm(lw) * lw
    return F / M, tq / I, Fl / m, dom, T


STATES = [
    dict(pos=(1.0, -2.0, 6.0), vel=(0.8, -0.4, 0.3), euler=(0.15, -0.2, 0.9), omega=(0.7, -0.5, 0.4),
         rotor_speeds=(230.0, 215.0, 240.0, 205.0), load_pos=(1.1, -1.95, 5.68), load_vel=(0.5, 0.2, -0.4)),
    dict(pos=(0.0, 0.0, 0.5), vel=(-0.5, 0.6, -0.7), euler=(-0.25, 0.1, -2.0), omega=(-0.6, 0.9, -0.3),
         rotor_speeds=(250.0, 260.0, 200.0, 220.0), load_pos=(-0.07, 0.09, 0.19), load_vel=(-0.3, 0.8, 0.2)),
    # dropping faster than the rotors' induced velocity (4 m/s: the vortex-ring state, inflow held there)
    dict(pos=(3.0, 1.0, 20.0), vel=(0.2, 0.1, -6.0), euler=(0.05, 0.08, 0.3), omega=(0.2, -0.1, 0.05),
         rotor_speeds=(200.0, 210.0, 205.0, 195.0), load_pos=(3.0, 1.0, 19.68), load_vel=(0.1, 0.0, -6.1)),
]


@pytest.mark.parametrize("k", range(len(STATES)))
def test_free_flight_derivatives_are_the_equations_of_the_flown_plant(k):
    """Tilted, rotating, climbing or sinking, in a gusting updraft, the cable stretched: every acceleration
    of the plant the emulator flies is what docs/physics.md's equations give (to 1e-9), so a flipped sign
    of any term (a thrust's arm, the gyroscopic term, the drag's direction, the cable's pull) fails."""
    ground = -0.3 if k == 1 else 0.0          # (state 1 in ground effect over ground 0.8 m below it)
    p = _plant({**FLOWN, "contact": {**FLOWN["contact"], "ground_z": ground}}, wind=WIND)
    P = p.params
    s = State.make(taut=True, **STATES[k])
    V = np.array([9.1, 7.9, 10.2, 8.4])
    d = p.derivatives(0.0, s, V)
    wind = WIND.velocity(0.0)
    a, wd, al, dom, T = _expected_free_flight(P, s, V, wind)
    o = p.outputs(s, V)
    assert o.rotor_thrusts == pytest.approx(T, rel=1e-9)
    assert d.rotor_speeds == pytest.approx(dom, rel=1e-9, abs=1e-9)
    assert d.vel == pytest.approx(a, rel=1e-9, abs=1e-9)
    assert d.omega == pytest.approx(wd, rel=1e-9, abs=1e-9)
    assert d.load_vel == pytest.approx(al, rel=1e-9, abs=1e-9)
    assert d.pos == pytest.approx(s.vel) and d.load_pos == pytest.approx(s.load_vel)
    # Euler kinematics: R(Theta + dTheta dt) = R (I + [w]x dt)
    h = 1e-7
    R0, R1 = rotation_matrix(*s.euler), rotation_matrix(*(np.asarray(s.euler) + h * d.euler))
    wx = np.array([[0, -s.omega[2], s.omega[1]], [s.omega[2], 0, -s.omega[0]], [-s.omega[1], s.omega[0], 0]])
    assert (R1 - R0) / h == pytest.approx(R0 @ wx, abs=1e-5)
    # the accelerometer: R^T (a + g e3)
    assert o.specific_force == pytest.approx(R0.T @ (a + [0, 0, P.vehicle_gravity]), rel=1e-9, abs=1e-9)
    # the battery: charge and energy rates
    assert d.charge_drawn == pytest.approx(o.battery_current, rel=1e-9)
    assert d.energy_drawn == pytest.approx(float(np.sum(o.motor_voltages * np.maximum(
        (o.motor_voltages - P.motor_ke * P.motor_gear_ratio * np.asarray(s.rotor_speeds)) / P.motor_resistance, 0))),
        rel=1e-9)


def test_the_rotation_is_the_thesis_matrix():
    phi, th, psi = 0.3, -0.4, 2.1
    c, s_ = math.cos, math.sin
    R = np.array([[c(psi) * c(th), c(psi) * s_(th) * s_(phi) - s_(psi) * c(phi), c(psi) * s_(th) * c(phi) + s_(psi) * s_(phi)],
                  [s_(psi) * c(th), s_(psi) * s_(th) * s_(phi) + c(psi) * c(phi), s_(psi) * s_(th) * c(phi) - c(psi) * s_(phi)],
                  [-s_(th), c(th) * s_(phi), c(th) * c(phi)]])
    assert rotation_matrix(phi, th, psi) == pytest.approx(R, abs=1e-15)


def test_the_wind_blows_where_its_law_says():
    law = FluidLaw(speed=3.0, speed_sines=((0.5, 2.0, 0.3),), azimuth_deg=30.0, azimuth_sines=((10.0, 1.0, 0.2),),
                   polar_deg=60.0)
    p = _plant(wind=law)
    s = State.make(pos=(0, 0, 10.0), load_pos=(0, 0, 9.7), taut=False)
    for t in (0.0, 0.7, 2.3):
        u = 3.0 + 0.5 * math.sin(2.0 * t + 0.3)
        az = math.radians(30.0 + 10.0 * math.sin(1.0 * t + 0.2))
        pol = math.radians(60.0)
        expect = u * np.array([math.sin(pol) * math.cos(az), math.sin(pol) * math.sin(az), math.cos(pol)])
        assert p.outputs(s.replace(t=t)).wind == pytest.approx(expect, rel=1e-12)


@pytest.mark.parametrize("extra", [FLOWN, {}])
def test_the_hover_trims_are_equilibria(extra):
    """The flown plant's and the seed's trims, high up and in ground effect: no acceleration anywhere."""
    for pos in ((0.0, 0.0, 3.0), (0.0, 0.0, 0.6)):
        for fill in (0.0, 3e-4):
            p = _plant(extra)
            s, v = p.trim_hover(pos, yaw=0.4, fill_volume=fill)
            d = p.derivatives(0.0, s, v)
            assert np.abs(d.vel).max() < 1e-9 and np.abs(d.omega).max() < 1e-9, (pos, fill)
            assert np.abs(d.load_vel).max() < 1e-9 and np.abs(d.rotor_speeds).max() < 1e-8


def test_the_canister_in_water_feels_buoyancy_drag_and_added_mass():
    """Half-submerged (its bottom 5 cm under the surface), moving through the current on a slack cable:
    buoyancy rho g V_cap up, water drag 1/2 C_d rho A |u| u on the wetted areas (horizontally the wet
    circular segment, vertically the waterline disc), air drag on the dry half, the added mass 1/2 rho V
    in its inertia."""
    cur = FluidLaw(speed=0.7, azimuth_deg=30.0, polar_deg=90.0)
    pool = box_water(-50, 50, -50, 50, surface_z=0.0, bottom_z=-5.0)
    p = _plant(FLOWN, current=cur, water=(pool,))
    P = p.params
    r, rho, g = P.canister_radius, P.water_density, P.vehicle_gravity
    s = State.make(pos=(0.1, 0.0, 0.28), load_pos=(0.1, 0.0, -0.05 + r), load_vel=(0.2, -0.1, 0.05), taut=False)
    h = 0.05
    vsub = cap_volume(h, r)
    u = cur.velocity(0.0) - np.asarray(s.load_vel)
    c = (r - h) / r
    a_side = r * r * math.acos(c) - (r - h) * math.sqrt(2 * r * h - h * h)
    a_top = math.pi * r * r
    F = np.array([0.0, 0.0, rho * g * vsub - P.canister_mass * g])
    kw = 0.5 * P.canister_water_cd * rho * np.linalg.norm(u)
    F += kw * np.array([a_side * u[0], a_side * u[1], a_top * u[2]])
    wv = -np.asarray(s.load_vel)
    F += 0.5 * P.air_load_cd * P.air_density * math.pi * r * r * (1 - vsub / (4 / 3 * math.pi * r ** 3)) * np.linalg.norm(wv) * wv
    meff = P.canister_mass + 0.5 * rho * vsub
    assert p.derivatives(0.0, s, np.zeros(4)).load_vel == pytest.approx(F / meff, rel=1e-9)
    assert p.outputs(s).buoyancy == pytest.approx(rho * g * vsub, rel=1e-12)
    # and it fills through its inlet, only when under water
    assert p.derivatives(0.0, s, np.zeros(4)).fill_volume > 0.0
    assert p.derivatives(0.0, s.replace(load_pos=(0.1, 0.0, 0.2)), np.zeros(4)).fill_volume == 0.0


def test_the_ground_holds_the_canister_up_and_friction_opposes_its_slide():
    p = _plant(FLOWN)
    P = p.params
    r = P.canister_radius
    s = State.make(pos=(0, 0, 3.0), load_pos=(0.0, 0.0, r - 1e-3), load_vel=(0.5, -0.3, 0.0), taut=False)
    a = p.derivatives(0.0, s, np.zeros(4)).load_vel
    assert a[2] > 0.0                                          # pushed up out of the ground
    slide = np.array([0.5, -0.3]) / math.hypot(0.5, -0.3)
    assert float(a[:2] @ slide) < 0.0 and abs(a[0] * 0.3 + a[1] * 0.5) < 1e-9 * abs(a[0])   # against the slide


def test_the_feet_hold_the_quad_up_right_it_and_resist_its_slide():
    """Rolled 0.1 rad right side down, pressed 5 mm into the ground, sliding +x: the ground pushes the quad
    up, rolls it back level (torque -x), and friction pushes -x."""
    p = _plant(FLOWN)
    P = p.params
    z = P.vehicle_leg_height - 0.005
    s = State.make(pos=(0, 0, z), vel=(0.3, 0.0, 0.0), euler=(0.1, 0.0, 0.0), load_pos=(0.2, 0.0, 0.05), taut=False)
    d = p.derivatives(0.0, s, np.zeros(4))
    assert d.vel[2] > 0.0 and d.omega[0] < 0.0 and d.vel[0] < 0.0
    assert p.outputs(s).leg_load > 0.0


def test_a_sunk_frame_is_buoyed_dragged_and_righted():
    pool = box_water(-50, 50, -50, 50, surface_z=0.0, bottom_z=-5.0)
    cur = FluidLaw(speed=0.5, azimuth_deg=0.0, polar_deg=90.0)
    p = _plant(FLOWN, current=cur, water=(pool,))
    P = p.params
    s = State.make(pos=(0, 0, -1.0), vel=(0.0, 0.2, -0.3), euler=(0.0, 0.0, 0.0), load_pos=(0.1, 0, -1.1), taut=False)
    d = p.derivatives(0.0, s, np.zeros(4))
    rho, g = P.water_density, P.vehicle_gravity
    u = np.array([0.5, -0.2, 0.3])
    va = -np.asarray(s.vel)                   # the still air relative to the quad (its quadratic drag)
    expect = (rho * g * P.frame_volume - P.vehicle_mass * g) * np.array([0, 0, 1.0]) \
        + 0.5 * rho * P.frame_water_cda * np.linalg.norm(u) * u + P.air_quad_drag * np.linalg.norm(va) * va
    assert d.vel == pytest.approx(expect / P.vehicle_mass, rel=1e-9)
    # floating rolled: the pods' buoyancy rights it
    s = State.make(pos=(0, 0, 0.0), euler=(0.1, 0.0, 0.0), load_pos=(0.1, 0, -0.1), taut=False)
    assert p.derivatives(0.0, s, np.zeros(4)).omega[0] < 0.0
    # floating level with its propellers half under water, spinning: each lifts b Omega^2 (1 - 1/2), in
    # the surface's ground effect (held at R/2); sunk, nothing
    om = np.array([200.0, 180.0, 220.0, 190.0])
    s = State.make(pos=(0, 0, 0.0), rotor_speeds=tuple(om), load_pos=(0.1, 0, -0.1), taut=False)
    T = p.outputs(s).rotor_thrusts
    assert T == pytest.approx(P.vehicle_thrust_factor * om ** 2 * 0.5 * _ground_factor(P, 0.0), rel=1e-9)
    assert np.all(p.outputs(s.replace(pos=(0, 0, -1.0))).rotor_thrusts == 0.0)


@pytest.mark.parametrize("bank_deg", [90.0, 45.0])
def test_a_bank_pushes_the_canister_back_into_the_water(bank_deg):
    """A canister 30 cm under the waterline pressed 4 mm into the bank of a pool whose shore is x = 5: the
    bank pushes it back over the water (-x), a sloping one up as well (against the same canister in
    open water: the bank's force alone)."""
    r = PlantParams.from_seed().canister_radius
    a = {}
    for name, x0 in (("bank", 5.0), ("open", 50.0)):
        pool = box_water(-x0, x0, -x0, x0, surface_z=0.0, bottom_z=-2.0, bank_deg=bank_deg)
        p = _plant(FLOWN, water=(pool,))
        # at 45 deg the bank at 0.3 m depth is 0.3 m out from the waterline: press into it there
        x = (5.0 - r + 0.004) if bank_deg == 90.0 else (5.0 - 0.3 - r * math.sqrt(2.0) + 0.004 * math.sqrt(2.0))
        s = State.make(pos=(x - 0.15, 0, -0.05), load_pos=(x, 0.0, -0.3), taut=False)
        a[name] = p.derivatives(0.0, s, np.zeros(4)).load_vel
    push = a["bank"] - a["open"]
    assert push[0] < -1.0 and abs(push[1]) < 1e-9
    if bank_deg < 90.0:
        assert push[2] > 1.0 and push[2] == pytest.approx(-push[0], rel=0.05)      # along the bank's normal
    else:
        assert abs(push[2]) < 1e-6 * abs(push[0])


def test_a_snap_taut_conserves_momentum_loses_energy_and_registers():
    """The seed's rigid cable: a canister falling past the cable's length is caught with an inelastic
    jerk: after it no relative velocity along the cable, the pair's momentum unchanged (gravity's impulse
    aside), kinetic energy lost, and the snatch registers count it with a positive peak."""
    p = Plant(PlantParams.from_dict({"air": {"quad_drag": 0.0, "load_cd": 0.0}}), Environment(), hold_attitude=True)
    P = p.params
    L = P.cable_length
    s = State.make(pos=(0, 0, 5.0), load_pos=(0.02, 0.0, 5.0 - P.cable_r_pen - L + 0.003), load_vel=(0.0, 0.0, -1.0),
                   taut=False)
    M, m, g = P.vehicle_mass, P.canister_mass, P.vehicle_gravity
    mom0 = M * np.asarray(s.vel) + m * np.asarray(s.load_vel)
    s1 = p.steps(s, np.zeros(4), 5)
    assert s1.taut
    mom1 = M * np.asarray(s1.vel) + m * np.asarray(s1.load_vel)
    assert mom1 == pytest.approx(mom0 - (M + m) * g * 5 * P.integration_dt * np.array([0, 0, 1.0]), abs=1e-9)
    d = np.asarray(s1.load_pos) - (np.asarray(s1.pos) + [0, 0, -P.cable_r_pen])
    assert abs(float(np.dot(d / np.linalg.norm(d), np.asarray(s1.load_vel) - s1.vel))) < 1e-9
    ke = lambda st: 0.5 * M * np.dot(st.vel, st.vel) + 0.5 * m * np.dot(st.load_vel, st.load_vel)
    assert ke(s1) < ke(s) - 0.01
    ev = p.events()
    assert ev.snatches == 1 and ev.snatch_peak_tension > m * g and ev.snatch_impulse > 0.0


def test_a_touchdown_registers_its_speed():
    p = Plant(PlantParams.from_seed(), Environment())
    P = p.params
    s = State.make(pos=(0, 0, P.vehicle_leg_height + 0.0005), vel=(0, 0, -1.0), load_pos=(0.2, 0, 0.05),
                   load_resting=True, taut=False)
    s = p.steps(s.replace(t=2.0), np.zeros(4), 5)
    ev = p.events()
    assert s.landed and ev.touchdown_speed == pytest.approx(1.0, abs=0.02) and ev.peak_leg_load > 0.0


def test_the_integrator_is_exact_on_a_free_fall():
    """RK4 integrates a polynomial trajectory exactly: a drag-free free fall (motors off, the canister
    falling beside it on a slack cable) lands where z0 + v t - g t^2 / 2 says, to rounding."""
    p = Plant(PlantParams.from_dict({"air": {"quad_drag": 0.0, "load_cd": 0.0}}), Environment())
    g = p.params.vehicle_gravity
    s = State.make(pos=(0, 0, 10.0), vel=(0.3, -0.2, 1.5), load_pos=(0.0, 0.0, 9.8), load_vel=(0.3, -0.2, 1.5),
                   taut=False)
    s1 = p.steps(s, np.zeros(4), 50)
    t = 50 * p.params.integration_dt
    assert s1.pos == pytest.approx(np.array([0.3 * t, -0.2 * t, 10.0 + 1.5 * t - 0.5 * g * t * t]), abs=1e-12)
    assert s1.vel == pytest.approx(np.array([0.3, -0.2, 1.5 - g * t]), abs=1e-12)
    assert s1.t == pytest.approx(t, abs=1e-15)


def test_the_battery_follows_its_discharge_curve_and_sags_under_load():
    """The 3S pack's terminal voltage at rest is the open-circuit curve at its state of charge (4.20 V a
    cell full, 3.27 empty, interpolated), under load V = (E0 + sqrt(E0^2 - 4 R P)) / 2 for the motors'
    power P (at the commanded voltages, each at most E0), and the current drawn what the motors then
    draw at min(V_cmd, V) over V."""
    p = _plant({})
    P = p.params
    cap = P.battery_capacity_mah * 3.6
    om = np.array([200.0, 210.0, 190.0, 205.0])
    V = np.array([9.0, 10.5, 8.0, 12.9])
    for soc in (0.97, 0.55, 0.15, 0.03):
        s = State.make(pos=(0, 0, 5.0), load_pos=(0, 0, 4.7), taut=False, charge_drawn=(1 - soc) * cap,
                       rotor_speeds=tuple(om))
        e0 = _ocv(soc, P.battery_cells)
        assert p.outputs(s).battery_voltage == pytest.approx(e0, rel=1e-12)
        vi = np.minimum(V, e0)
        im = (vi - P.motor_ke * P.motor_gear_ratio * om) / P.motor_resistance
        pwr = float(np.sum(np.where(im > 0, vi * im, 0.0)))
        vbus = 0.5 * (e0 + math.sqrt(e0 * e0 - 4 * P.battery_internal_resistance * pwr))
        o = p.outputs(s, V)
        assert o.battery_voltage == pytest.approx(vbus, rel=1e-12) and vbus < e0
        v2 = np.minimum(V, vbus)                  # what the motors get, and draw the current at
        i2 = (v2 - P.motor_ke * P.motor_gear_ratio * om) / P.motor_resistance
        assert o.battery_current == pytest.approx(float(np.sum(np.where(i2 > 0, v2 * i2, 0.0))) / vbus, rel=1e-12)
        assert o.motor_voltages == pytest.approx(v2, rel=1e-12)
