"""Water: buoyancy from the spherical cap (Archimedes), sinking when full, orifice-law fill."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from physics import Plant, PlantParams, State, box_water

POOL = box_water(-20, 20, -20, 20, surface_z=0.0, bottom_z=-2.0)


def cap_volume(h, r):
    return math.pi * h * h * (3 * r - h) / 3


def draft_for(mass, rho, r):
    """Archimedes: submerged cap volume = mass / rho; solve for the cap height (draft)."""
    return brentq(lambda h: cap_volume(h, r) - mass / rho, 0.0, 2 * r, xtol=1e-15)


def test_empty_canister_floats_at_archimedes_draft():
    """Canister released at rest 5 mm too high on a slack cable (quad held above): it settles to the
    draft Archimedes gives. The 0.5 mm inlet (smallest allowed) keeps the fill to ~0.3 ml in 4 s; the
    comparison uses the mass at the time. Tolerance 0.1 mm on a 28.3 mm draft: the heave oscillation
    (20 rad/s, decaying by quadratic drag) averages out over the last second to ~1e-5 m; an error in the
    cap formula, water density or g shows up at the mm level."""
    P = PlantParams.from_dict({"canister": {"inlet_diameter": 0.0005}})
    p = Plant(P, hold_quad=True, water=[POOL])
    r, rho = P.canister_radius, P.water_density
    h0 = draft_for(P.canister_mass, rho, r)
    assert 0.028 < h0 < 0.029  # 0.1 kg / 987 kg/m^3 = 101 ml submerged of the 524 ml sphere
    s = State.make(pos=(0, 0, 0.3), load_pos=(0, 0, r - h0 + 0.005), taut=False)
    s = p.steps(s, np.zeros(4), 3000)
    zs = []
    for _ in range(1000):
        s = p.steps(s, np.zeros(4), 1)
        zs.append(s.load_pos[2])
    assert not s.taut
    m_now = P.canister_mass + rho * s.fill_volume
    z_arch = POOL.surface_z + r - draft_for(m_now, rho, r)
    print(f"float: mean rest height {np.mean(zs):.6f} m, Archimedes {z_arch:.6f} m, fill "
          f"{s.fill_volume * 1e6:.2f} ml")
    assert 0 < s.fill_volume < 1e-6
    assert abs(np.mean(zs) - z_arch) < 1e-4
    out = p.outputs(s)
    assert out.submerged_fraction == pytest.approx(cap_volume(r - (s.load_pos[2] - 0.0), r)
                                                   / P.canister_volume, rel=1e-9)


def test_full_canister_sinks_to_the_bottom():
    """Full (524 ml + 0.1 kg = 0.617 kg against 0.517 kg of displaced water): released at the surface
    with a slack cable over a 15 cm deep pool, it sinks and rests on the bottom; an empty one from the
    same place rises to float."""
    shallow = box_water(-20, 20, -20, 20, surface_z=0.0, bottom_z=-0.15)
    P = PlantParams.from_seed()
    p = Plant(P, hold_quad=True, water=[shallow])
    r = P.canister_radius
    start = State.make(pos=(0, 0, 0.1), load_pos=(0, 0, -r), taut=False)
    full = p.steps(start.replace(fill_volume=P.canister_volume), np.zeros(4), 3000)
    assert full.load_pos[2] < shallow.bottom_z + r + 1e-3
    assert abs(full.load_vel[2]) < 1e-3 and not full.taut
    assert full.fill_volume == P.canister_volume
    empty = p.steps(start, np.zeros(4), 300)
    assert empty.load_pos[2] > -r + 0.02  # risen towards its ~28 mm draft


def _anchored(P, z_quad=-1.0):
    """Test rig: quad held 1 m under water, buoyant canister straight above it on the taut cable."""
    p = Plant(P, hold_quad=True, water=[POOL])
    att = np.array([0, 0, z_quad - P.cable_r_pen])
    s = State.make(pos=(0, 0, z_quad), load_pos=att + [0, 0, P.cable_length], taut=True)
    return p, s


def test_fill_rate_follows_orifice_law():
    """dV/dt = Cd A sqrt(2 g (H - h_in)) with A = pi d^2 / 4 of the documented inlet (6 mm, Cd 0.61),
    H the inlet depth, h_in the inner water level (cap height of the fill). Checked pointwise (1e-12)
    and integrated over 5 s against scipy (1e-6: RK4 vs the adaptive solver's rtol 1e-10)."""
    P = PlantParams.from_seed()
    assert P.canister_inlet_diameter == 0.006 and P.canister_inlet_cd == 0.61
    A = math.pi * P.canister_inlet_diameter ** 2 / 4
    r, g = P.canister_radius, P.vehicle_gravity
    p, s = _anchored(P)
    H = POOL.surface_z - (s.load_pos[2] - r)
    assert abs(H - 0.85) < 1e-12

    def rate(v):
        h_in = brentq(lambda h: cap_volume(h, r) - v, 0, 2 * r, xtol=1e-15) if v > 0 else 0.0
        return P.canister_inlet_cd * A * math.sqrt(2 * g * (H - h_in))

    for v in (0.0, 1e-4, 3e-4, 5e-4):
        dx = p.derivatives(0.0, s.replace(fill_volume=v), np.zeros(4))
        assert dx.fill_volume == pytest.approx(rate(v), rel=1e-12)
    assert rate(0.0) == pytest.approx(7.04e-5, rel=0.001)   # 70 ml/s at 0.85 m
    s5 = p.steps(s, np.zeros(4), 5000)
    assert abs(s5.load_pos[2] - s.load_pos[2]) < 1e-9   # rig held still (buoyancy > weight)
    sol = solve_ivp(lambda t, y: [rate(y[0])], (0, 5), [0.0], rtol=1e-10, atol=1e-15)
    print(f"fill after 5 s at 0.85 m: {s5.fill_volume * 1e6:.3f} ml (orifice law {sol.y[0, -1] * 1e6:.3f} ml)")
    assert s5.fill_volume == pytest.approx(sol.y[0, -1], rel=1e-6)


def test_fill_stops_when_full_and_not_out_of_water():
    P = PlantParams.from_seed()
    p, s = _anchored(P)
    s = p.steps(s, np.zeros(4), 40_000)
    assert s.fill_volume == P.canister_volume          # clamped exactly at the inner volume
    assert p.derivatives(s.t, s, np.zeros(4)).fill_volume == 0.0
    assert p.outputs(s).fill_ml == pytest.approx(523.599, abs=1e-3)
    # heavier than the water it displaces now: it hangs below the submerged quad
    assert s.load_pos[2] < -1.0 - P.cable_r_pen - 0.2
    # out of the water: hovering over the pool (load 1.7 m above the surface) and over dry ground
    for water in ([POOL], []):
        pa = Plant(P, water=water)
        s, v = pa.trim_hover(pos=(0, 0, 2.0))
        s = pa.steps(s, v, 2000)
        assert s.fill_volume == 0.0 and pa.outputs(s).submerged_fraction == 0.0
    # check valve: a partly filled canister lifted out keeps its water
    pa = Plant(P, water=[POOL])
    s, v = pa.trim_hover(pos=(0, 0, 2.0), fill_volume=2e-4)
    s = pa.steps(s, v, 1000)
    assert s.fill_volume == 2e-4
