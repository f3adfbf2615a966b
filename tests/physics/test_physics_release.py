"""The load's release (``Plant.release_load``: a gripper opening, the cable parting): from then on the
cable carries nothing, the canister moves on its own (falls, floats) and the quad holding the same
voltages has more thrust than it needs; the flag off changes no bit (the reference flights)."""
import pytest

from physics import Environment, Plant, PlantParams
from physics.environment import WaterBody


def _hover(elastic=False):
    P = PlantParams.from_dict({"air": {"load_cd": 0.0}, "cable": {"elastic": 1 if elastic else 0}})
    p = Plant(P, environment=Environment())
    s, v = p.trim_hover(pos=(0.0, 0.0, 20.0))
    return p, s, v


@pytest.mark.parametrize("elastic", [False, True])
def test_released_load_falls_freely_and_the_quad_climbs_on_the_hover_voltages(elastic):
    p, s, v = _hover(elastic)
    for _ in range(200):                        # 0.2 s of hover: the cable holds the canister
        s = p.step(s, v)
    out = p.outputs(s, v)
    assert out.tension > 0.5 and out.taut
    assert not p.load_released
    z_load, z_quad = float(s.load_pos[2]), float(s.pos[2])
    p.release_load()
    assert p.load_released
    t = 0.0
    for _ in range(500):                        # 0.5 s after the release
        s = p.step(s, v)
        t += p.dt
        o = p.outputs(s, v)
        assert o.tension == 0.0 and not o.taut
    g = p.params.vehicle_gravity
    # the canister falls as a free body (no drag): z = z0 - g t^2 / 2
    assert float(s.load_pos[2]) == pytest.approx(z_load - 0.5 * g * t * t, abs=0.02)
    # the quad, on the voltages that held quad + canister, accelerates upwards by m_load g / M
    a = p.params.canister_mass * g / p.params.vehicle_mass
    assert float(s.pos[2]) - z_quad == pytest.approx(0.5 * a * t * t, rel=0.1)
    assert float(s.pos[2]) > z_quad + 0.05
    assert p.events().snatches == 0             # the cable never catches it again


def test_released_canister_floats_on_the_water_on_its_own():
    """Dropped over the water it ends floating at rest at the surface, far below the quad, which the
    cable would never allow (0.3 m)."""
    pond = WaterBody("pond", ((-50, -50), (50, -50), (50, 50), (-50, 50)), surface_z=0.0, bottom_z=-2.0)
    p = Plant(PlantParams.from_dict({}), environment=Environment.preset("calm", water=(pond,)))
    s, v = p.trim_hover(pos=(0.0, 0.0, 3.0))
    p.release_load()
    for _ in range(6000):                       # 6 s, the quad held on its voltages (it climbs)
        s = p.step(s, v)
    o = p.outputs(s, v)
    assert 0.2 < o.submerged_fraction < 0.9     # floating
    assert abs(float(s.load_vel[2])) < 0.05
    assert float(s.pos[2]) - float(s.load_pos[2]) > 3.0
    assert o.tension == 0.0
