"""The plant's fault inputs (``physics.faults``: what the SIM_* parameters change): the wind and the current
replaced live, a motor weakened or dead, the battery re-initialised to a voltage or given another capacity,
the inlet clogged, a snag that holds the canister until its breaking force. Each coefficient is pinned
here; at their defaults none changes a bit of a flight (tests/system/reference_flights.py)."""
import math

import numpy as np
import pytest

from physics import Environment, Plant, PlantParams
from physics.environment import FluidLaw, WaterBody
from physics.layout import P

POND = WaterBody("pond", ((-50, -50), (50, -50), (50, 50), (-50, 50)), surface_z=0.0, bottom_z=-2.0)


def _plant(**kw):
    params = PlantParams.from_dict(kw.pop("plant", {}))
    return Plant(params, environment=Environment.preset("calm", water=(POND,)), **kw)


def test_the_defaults_leave_the_kernels_vector_as_it_was():
    p = PlantParams.from_seed().vector()
    assert tuple(p[P.MOT_MUL:P.MOT_MUL + 4]) == (1.0, 1.0, 1.0, 1.0)
    assert p[P.FILL_MUL] == 1.0 and p[P.SOC_OFS] == 0.0 and p[P.SNAG_F] == 0.0 and p[P.SNAG_ON] == 0.0


def test_a_wind_set_live_blows_at_the_next_evaluation_with_the_quads_drag():
    pl = _plant()
    s, v = pl.trim_hover(pos=(0.0, 0.0, 20.0))
    a0 = pl.derivatives(0.0, s, v).vel
    pl.set_fluid("wind", FluidLaw(speed=8.0, azimuth_deg=90.0))       # 8 m/s towards the north (+y)
    a1 = pl.derivatives(0.0, s, v).vel
    K, M = pl.params.air_quad_drag, pl.params.vehicle_mass
    # the quad at rest: F = K |w| w; the canister hanging below it is dragged too (through the cable)
    assert np.allclose(pl.outputs(s, v).wind, (0.0, 8.0, 0.0), atol=1e-12)
    assert a1[0] == pytest.approx(a0[0], abs=1e-12)
    assert a1[1] - a0[1] > K * 64.0 / (M + pl.params.canister_mass) * 0.9
    s2 = pl.steps(s, v, 500)
    assert float(s2.pos[1]) > 0.05                                     # drifting north


def test_a_current_set_live_drags_the_wetted_canister():
    pl = _plant()
    s, v = pl.trim_hover(pos=(0.0, 0.0, 0.3))                           # the canister's centre just under water
    pl.set_fluid("current", FluidLaw(speed=0.7, azimuth_deg=0.0))
    assert np.allclose(pl.outputs(s, v).current, (0.7, 0.0, 0.0), atol=1e-12)
    d = pl.derivatives(0.0, s, v)
    assert float(d.load_vel[0]) > 0.1                                  # pushed east


@pytest.mark.parametrize("motor", [1, 2, 3, 4])
@pytest.mark.parametrize("mul", [0.0, 0.6])
def test_a_weakened_motor_gets_that_fraction_of_its_voltage(motor, mul):
    """hold_quad: the rotors settle at the steady speed of mul x the commanded voltage (the others at
    the commanded one's)."""
    pl = _plant(hold_quad=True)
    s, v = pl.trim_hover(pos=(0.0, 0.0, 20.0))
    muls = [1.0] * 4
    muls[motor - 1] = mul
    pl.motor_multipliers = muls
    s = pl.steps(s, v, 3000)                                           # 3 s: many motor time constants
    par = pl.params
    for i in range(4):
        want = par.motor_steady_speed(v[i] * muls[i]) if muls[i] > 0 else 0.0
        assert float(s.rotor_speeds[i]) == pytest.approx(want, abs=0.05), (i, muls)


def test_a_dead_motor_rolls_the_free_quad_towards_it():
    pl = _plant()
    s, v = pl.trim_hover(pos=(0.0, 0.0, 20.0))
    pl.motor_multipliers = (1.0, 0.0, 1.0, 1.0)                         # motor 2 (right, -y) dead
    s = pl.steps(s, v, 300)
    assert float(s.euler[0]) > 0.2          # positive roll: the left (+y) side up, the right side down
    assert float(s.pos[2]) < 20.0


def test_the_battery_reinitialised_to_a_voltage_reads_it_unloaded_and_keeps_counting():
    pl = _plant()
    s, v = pl.trim_hover(pos=(0.0, 0.0, 20.0))
    s = pl.steps(s, v, 2000)                                           # draw some charge
    drawn = float(s.charge_drawn)
    assert drawn > 0.0
    pl.set_battery(drawn, voltage=11.1)
    out = pl.outputs(s)                                                # no load: the open-circuit voltage
    assert out.battery_voltage == pytest.approx(11.1, abs=1e-9)
    assert out.charge_drawn_mah == pytest.approx(drawn / 3.6)          # the charge drawn is not reset
    assert out.battery_soc == pytest.approx(float(np.interp(11.1 / 3, [3.69, 3.73], [0.1, 0.2])), abs=1e-9)
    s2 = pl.steps(s, v, 1000)
    assert pl.outputs(s2).battery_voltage < 11.1                       # and falls as charge is drawn
    pl.set_battery(float(s2.charge_drawn), voltage=20.0)               # above full: full
    assert pl.outputs(s2).battery_voltage == pytest.approx(12.6, abs=1e-9)


def test_a_new_capacity_changes_how_fast_the_voltage_falls_and_zero_holds_it():
    pl = _plant()
    s, v = pl.trim_hover(pos=(0.0, 0.0, 20.0))
    pl.set_battery(0.0, voltage=12.0, capacity_mah=500.0)
    e0 = pl.outputs(s).battery_voltage
    s1 = pl.steps(s, v, 2000)
    drop_small = e0 - pl.outputs(s1).battery_voltage
    pl2 = _plant()
    pl2.set_battery(0.0, voltage=12.0, capacity_mah=5000.0)
    s2 = pl2.steps(s, v, 2000)
    drop_big = pl2.outputs(s).battery_voltage - pl2.outputs(s2).battery_voltage
    assert drop_small > 5.0 * drop_big > 0.0
    pl3 = _plant()
    pl3.set_battery(0.0, voltage=11.5, capacity_mah=0.0)               # 0: unlimited, the voltage stays
    s3 = pl3.steps(s, v, 2000)
    assert pl3.outputs(s3).battery_voltage == pytest.approx(11.5, abs=1e-12)


@pytest.mark.parametrize("clog", [0.25, 0.5, 1.0])
def test_a_clogged_inlet_passes_the_rest_of_the_orifice_flow(clog):
    pl = _plant()
    s, v = pl.trim_hover(pos=(0.0, 0.0, 0.25))                         # the canister dipped
    clear = float(pl.derivatives(0.0, s, v).fill_volume)
    par = pl.params
    head = 0.0 - (float(s.load_pos[2]) - par.canister_radius)          # the inlet's depth, the canister empty
    assert clear == pytest.approx(par.canister_inlet_cd * math.pi * par.canister_inlet_diameter ** 2 / 4
                                  * math.sqrt(2.0 * par.vehicle_gravity * head), rel=1e-12)
    pl.set_inlet_clog(clog)
    assert float(pl.derivatives(0.0, s, v).fill_volume) == pytest.approx(clear * (1.0 - clog), rel=1e-12,
                                                                          abs=1e-18)


def _dipped_and_snagged(force: float):
    """The quad held 0.28 m above the pond, its canister hanging in the water on the elastic cord, a snag
    of ``force`` armed and caught."""
    pl = _plant(plant={"cable": {"elastic": 1}}, hold_quad=True)
    s, v = pl.trim_hover(pos=(0.0, 0.0, 0.28))
    pl.snag(force)
    s = pl.steps(s, v, 10)
    return pl, s, v


def test_a_snag_catches_the_canister_in_the_water_and_holds_it_by_its_stiffness():
    pl, s, v = _dipped_and_snagged(1000.0)
    ev = pl.events()
    assert ev.snags == 1 and ev.snag_breaks == 0 and pl.snagged
    anchor = pl.kernel_vectors[0][P.SNAG_X:P.SNAG_X + 3].copy()
    # raise the quad 2 mm at a time: the snag's spring and the cord share the pull; at rest the canister
    # sits pull / k above the anchor (contact.snag_stiffness)
    for _ in range(20):
        s = s.replace(pos=s.pos + np.array([0.0, 0.0, 0.002]))
        s = pl.steps(s, v, 200)
    out = pl.outputs(s, v)
    pull = float(pl.registers()[pl_aux("SNAG_PULL")])
    k = pl.params.contact_snag_stiffness
    stretch = float(np.linalg.norm(np.asarray(s.load_pos) - anchor))
    assert pull == pytest.approx(k * stretch, rel=0.02)
    assert out.tension > 2.0 * pl.params.canister_mass * 9.8          # the cord pulls hard: held
    assert pl.snagged


def pl_aux(name):
    from physics.layout import AUX
    return getattr(AUX, name)


def test_a_snag_breaks_when_the_pull_exceeds_its_breaking_force_and_frees_the_canister_for_good():
    pl, s, v = _dipped_and_snagged(8.0)
    pulls = []
    for _ in range(200):                        # 1 mm at a time: the pull rises by ~0.5 N
        s = s.replace(pos=s.pos + np.array([0.0, 0.0, 0.001]))
        s = pl.steps(s, v, 20)
        pulls.append(float(pl.registers()[pl_aux("SNAG_PULL")]))
        if not pl.snagged:
            break
    ev = pl.events()
    assert ev.snag_breaks == 1 and not pl.snagged
    assert 8.0 < ev.snag_break_pull < 8.0 + 1.0                       # at the breaking force (a step's rise)
    assert max(pulls[:-1]) <= 8.0
    assert math.isfinite(ev.snag_broke_at)
    s = pl.steps(s, v, 500)
    assert pl.events().snags == 1                                      # it does not catch again (disarmed)
    assert pl.outputs(s, v).tension < 3.0                              # the cord holds only the canister now


def test_a_snag_set_to_zero_lets_go_at_once():
    pl, s, v = _dipped_and_snagged(1000.0)
    assert pl.snagged
    pl.snag(0.0)
    assert not pl.snagged
    s = pl.steps(s, v, 10)
    assert pl.events().snags == 1 and pl.events().snag_breaks == 0


def test_a_stiff_snag_the_step_cannot_integrate_is_refused_with_the_limit():
    with pytest.raises(ValueError, match="contact.snag_stiffness"):
        PlantParams.from_dict({"contact": {"snag_stiffness": 1e5}, "integration": {"dt": 0.002}})


def test_the_snags_force_is_its_spring_and_its_critical_damping():
    """A canister held by a snag 2 cm from the anchor, moving at 0.1 m/s, on a slack cord in the air:
    its acceleration changes by (-k s - 2 sqrt(k m) v) / m."""
    pl = _plant(plant={"cable": {"elastic": 1}, "air": {"load_cd": 0.0}}, hold_quad=True)
    s, v = pl.trim_hover(pos=(0.0, 0.0, 20.0))
    s = s.replace(load_pos=s.load_pos + np.array([0.0, 0.0, 0.05]), load_vel=np.array([0.1, 0.0, 0.0]))  # slack
    free = pl.derivatives(0.0, s, v).load_vel.copy()
    p = pl.kernel_vectors[0]
    p[P.SNAG_ON] = 1.0
    p[P.SNAG_X:P.SNAG_X + 3] = np.asarray(s.load_pos) - np.array([0.02, 0.0, 0.0])
    held = pl.derivatives(0.0, s, v).load_vel
    k, m = pl.params.contact_snag_stiffness, pl.params.canister_mass
    assert float(held[0] - free[0]) == pytest.approx((-k * 0.02 - 2.0 * math.sqrt(k * m) * 0.1) / m, rel=1e-9)
    assert float(held[2] - free[2]) == pytest.approx(0.0, abs=1e-9)
