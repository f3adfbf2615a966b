"""Shores: the ground across a water body's edge is the bank profile (physics.terrain), met at its closest
point. A canister towed across a shore stays physical: no energy from nowhere, accelerations no larger than
the contact's own impact, and it slides on a dry bank as Coulomb friction says.

Before (prism water bodies, the ground jumping at the polygon): the same tow at 1 m/s over a vertical edge
sank the canister 9 cm into the ground and launched it at 7.4 m/s (5,600 m/s^2, 0.4 m up)."""
import math

import numpy as np
import pytest

from physics import Plant, PlantParams, State, box_water


def _tow(P, bank_deg, steps=3000, speed=1.0):
    """Water for x < 0 (surface = ground = 0, bottom -1 m) with a bank at ``bank_deg``; the quad held at
    0.2 m and moved at ``speed`` towards +x; the full canister hanging submerged at first (centre -0.1 m).
    Yields (plant, state) after every step."""
    pool = box_water(-50, 0, -20, 20, surface_z=0.0, bottom_z=-1.0, bank_deg=bank_deg)
    p = Plant(P, hold_quad=True, water=[pool])
    s, _ = p.trim_hover((-1.0, 0, 0.2), fill_volume=P.canister_volume)
    s = s.replace(vel=(speed, 0, 0), load_vel=(speed, 0, 0))
    for _ in range(steps):
        s = p.step(s, np.zeros(4))
        s = s.replace(pos=s.pos + np.array([speed * p.dt, 0, 0]))
        yield p, s


def _buoyancy_potential(z, x, r, rho, g):
    """U with dU/dz = -(buoyancy) for a sphere of radius r whose centre is at z, water surface 0 for
    x < 0 (none beyond): -rho g (integral of the submerged cap volume over its depth)."""
    if x > 0.0:
        return 0.0
    depth = -(z - r)
    h = min(max(depth, 0.0), 2 * r)
    integral = math.pi * (r * h ** 3 / 3 - h ** 4 / 12)
    if depth > 2 * r:
        integral += 4 / 3 * math.pi * r ** 3 * (depth - 2 * r)
    return rho * g * integral


@pytest.mark.parametrize("bank_deg", [90.0, 45.0, 20.0])
def test_towed_canister_gains_no_energy_crossing_a_shore(bank_deg):
    """Conservative canister (no drag, no friction, no added mass) on the elastic cable, towed at 1 m/s out
    of the water, up the bank or the wall and onto the land: its energy (kinetic + weight + buoyancy
    potential) never exceeds the start's plus the cable's work on it (the contact's damping only takes)."""
    P = PlantParams.from_dict({"cable": {"elastic": 1}, "canister": {"added_mass": 0.0, "water_cd": 0.0},
                               "air": {"load_cd": 0.0}, "contact": {"friction": 0.0}})
    r, rho, g = P.canister_radius, P.water_density, P.vehicle_gravity
    m = P.canister_mass + rho * P.canister_volume

    def energy(s):
        v, z = s.load_vel, s.load_pos[2]
        return 0.5 * m * v @ v + m * g * z + _buoyancy_potential(z, s.load_pos[0], r, rho, g)

    def cable_power(p, s):
        d = s.load_pos - (s.pos + [0, 0, -P.cable_r_pen])
        return -p.outputs(s).tension * (d / np.linalg.norm(d)) @ s.load_vel

    E0 = W = None
    worst = -math.inf
    for p, s in _tow(P, bank_deg):
        if E0 is None:
            E0, W, pw = energy(s), 0.0, cable_power(p, s)
            continue
        pn = cable_power(p, s)
        W += 0.5 * (pw + pn) * p.dt
        pw = pn
        worst = max(worst, energy(s) - E0 - W)
    assert s.load_pos[0] > 1.0 and s.load_pos[2] == pytest.approx(r, abs=1e-3)   # dragged onto the land
    print(f"bank {bank_deg} deg: largest energy gain beyond the cable's work {worst:+.1e} J (cable work {W:.2f} J)")
    assert worst < 1e-6


@pytest.mark.parametrize("bank_deg", [90.0, 20.0])
def test_towed_canister_acceleration_stays_that_of_an_impact(bank_deg):
    """The seed canister (rigid cable, drag, friction, added mass) towed at 1 m/s across the shore: its
    acceleration never exceeds that of hitting the ground head-on at the tow speed, 2 v sqrt(k / m) for
    the critically damped contact (360 m/s^2 for the full canister; steps with a cable snatch, an impulse,
    are left out); it ends resting on the land at its radius."""
    P = PlantParams.from_seed()
    m = P.canister_mass + P.water_density * P.canister_volume
    bound = 2 * 1.0 * math.sqrt(P.contact_load_stiffness / m)
    prev, worst, top, snaps = None, 0.0, -math.inf, 0
    for p, s in _tow(P, bank_deg):
        n = p.events().snatches
        if prev is not None and n == snaps:
            worst = max(worst, np.linalg.norm(s.load_vel - prev) / p.dt)
        prev, snaps = s.load_vel, n
        top = max(top, s.load_pos[2])
    print(f"bank {bank_deg} deg: peak acceleration {worst:.0f} m/s^2 (bound {bound:.0f}), highest {top:.3f} m")
    assert worst < bound
    assert s.load_pos[0] > 1.0 and s.load_pos[2] == pytest.approx(P.canister_radius, abs=1e-3)


def _dry_bank_plant(friction, bank_deg):
    """A lake 10 m below the ground (for x < 0) with a bank at ``bank_deg``: its dry part rises from the
    waterline (x = 0, z = -10) to the ground at x = 10 cot(bank). Quad held far above on a long cable."""
    lake = box_water(-500, 0, -500, 500, surface_z=-10.0, bottom_z=-12.0, bank_deg=bank_deg)
    P = PlantParams.from_dict({"cable": {"length": 20.0}, "contact": {"friction": friction}, "air": {"load_cd": 0.0}})
    return Plant(P, hold_quad=True, water=[lake]), P


def _on_bank(P, bank_deg, x=5.0):
    a = math.radians(bank_deg)
    z_ground = -10.0 + x * math.tan(a)
    n = np.array([-math.sin(a), 0.0, math.cos(a)])       # out of the bank
    return State.make(pos=(x, 0, z_ground + 12.0), load_pos=np.array([x, 0, z_ground]) + P.canister_radius * n,
                      taut=False)


def test_canister_slides_down_a_dry_bank_as_coulomb_friction_says():
    """On a 30 deg bank with friction 0.3 the canister slides down with a = g (sin 30 - 0.3 cos 30)
    = 2.354 m/s^2 along the slope (measured between 0.5 s and 1 s, past the friction's viscous
    regularisation at low speed), pressing on it with m g cos 30 (0.849 N)."""
    p, P = _dry_bank_plant(0.3, 30.0)
    s = p.steps(_on_bank(P, 30.0), np.zeros(4), 500)
    v1, o = s.load_vel, p.outputs(s)
    s = p.steps(s, np.zeros(4), 500)
    a = (s.load_vel - v1) / 0.5
    a_expect = P.vehicle_gravity * (math.sin(math.radians(30)) - 0.3 * math.cos(math.radians(30)))
    assert a_expect == pytest.approx(2.354, abs=1e-3)
    along = np.array([-math.cos(math.radians(30)), 0.0, -math.sin(math.radians(30))])   # downhill
    assert a @ along == pytest.approx(a_expect, rel=2e-3)
    assert np.linalg.norm(a - (a @ along) * along) < 1e-3 * a_expect
    assert o.load_on_ground


def test_canister_rests_on_a_bank_flatter_than_its_friction_angle():
    """On a 20 deg bank with friction 0.6 (tan 20 deg = 0.36 < 0.6) the canister settles, the static
    friction latch holds it and 20 s later it has not crept (1e-9 m)."""
    p, P = _dry_bank_plant(0.6, 20.0)
    s = p.steps(_on_bank(P, 20.0), np.zeros(4), 1000)
    assert s.load_resting
    x0 = s.load_pos
    s = p.steps(s, np.zeros(4), 20_000)
    assert s.load_resting and np.max(np.abs(s.load_pos - x0)) < 1e-9
