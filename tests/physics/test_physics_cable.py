"""The cable's snatch: with the optional elastic cable (tension-only spring EA/L with damping) the tension
telemetry shows the peak; with the seed's rigid rod the jerk is an impulse and the plant reports its
equivalent peak for the same stiffness. Defaults: EA = 2 kN (1 mm nylon), L = 0.25 m -> k = 8000 N/m."""
import math

import numpy as np
import pytest

from physics import ConfigError, Environment, Plant, PlantParams, State

K_CABLE = 2000.0 / 0.25


def _drop(extra, fall=0.05):
    """Quad held; the empty canister released at rest ``fall`` short of the cable's length straight below
    the attachment (no air drag): it falls freely and the cable catches it at sqrt(2 g fall)."""
    P = PlantParams.from_dict({"air": {"load_cd": 0.0}, **extra})
    p = Plant(P, environment=Environment(), hold_quad=True)
    att = np.array([0, 0, 5.0 - P.cable_r_pen])
    s = State.make(pos=(0, 0, 5.0), load_pos=att - [0, 0, P.cable_length - fall], taut=False)
    return p, s


def test_elastic_tension_is_stretch_times_stiffness_plus_damping():
    """T = (EA/L)(|d| - L) + c d|d|/dt while stretched, never negative, 0 when slack."""
    P = PlantParams.from_dict({"cable": {"elastic": 1}})
    assert P.cable_stiffness == pytest.approx(K_CABLE)
    p = Plant(P, environment=Environment(), hold_quad=True)
    att = np.array([0, 0, 5.0 - P.cable_r_pen])
    n = np.array([0.6, 0.0, -0.8])
    for stretch, v_rad, expect in ((1e-3, 0.0, 8.0), (1e-3, 0.4, 8.0 + 2.5 * 0.4), (1e-3, -4.0, 0.0),
                                   (-1e-3, 1.0, 0.0)):
        s = State.make(pos=(0, 0, 5.0), load_pos=att + (P.cable_length + stretch) * n, load_vel=v_rad * n)
        assert p.outputs(s).tension == pytest.approx(expect, abs=1e-9)
        assert p.outputs(s).taut == (stretch > 0)


def test_elastic_snatch_peak_is_the_spring_catch():
    """The undamped cable catches the canister falling at v = 0.99 m/s (5 cm): energy gives the peak
    T = m g + sqrt((m g)^2 + k m v^2) = 29.0 N, sampled at the 1 kHz steps (within 1.5 %); the tension
    output shows it and the event registers hold it: one snatch, its peak."""
    p, s = _drop({"cable": {"elastic": 1, "damping": 0.0}})
    m, g = 0.1, 9.8
    v = math.sqrt(2 * g * 0.05)
    expect = m * g + math.sqrt((m * g) ** 2 + K_CABLE * m * v * v)
    assert expect == pytest.approx(29.0, abs=0.05)
    peak = 0.0
    for _ in range(150):
        s = p.step(s, np.zeros(4))
        peak = max(peak, p.outputs(s).tension)
    ev = p.events()
    assert ev.snatches == 1 and ev.snatch_impulse == 0.0
    assert ev.snatch_peak_tension == peak
    assert peak == pytest.approx(expect, rel=0.015)


def test_rigid_cable_reports_the_equivalent_snatch_peak():
    """The rigid rod stops the same canister in one inelastic jerk, impulse J = m v = 0.099 N s, and
    reports the peak the elastic cable of the same EA would have made: J sqrt(k / m) + the tension right
    after (m g), within 1 % of the elastic cable's measured 29.0 N; the tension output itself shows
    only m g (the issue's "1.13 N")."""
    p, s = _drop({})
    v = math.sqrt(2 * 9.8 * 0.05)
    tension = []
    for _ in range(150):
        s = p.step(s, np.zeros(4))
        tension.append(p.outputs(s).tension)
    ev = p.events()
    assert ev.snatches == 1
    assert ev.snatch_impulse == pytest.approx(0.1 * v, rel=1e-3)
    assert ev.snatch_peak_tension == pytest.approx(0.1 * v * math.sqrt(K_CABLE / 0.1) + 0.98, rel=1e-3)
    pe, se = _drop({"cable": {"elastic": 1, "damping": 0.0}})
    for _ in range(150):
        se = pe.step(se, np.zeros(4))
    assert ev.snatch_peak_tension == pytest.approx(pe.events().snatch_peak_tension, rel=0.01)
    assert max(tension) < 1.5


def test_elastic_hover_trim_is_exact():
    """trim_hover hangs the canister on the elastic cable stretched by m g / k = 0.1225 mm: 10 s open loop
    from it nothing moves (1e-9 m), the tension is m g."""
    P = PlantParams.from_dict({"cable": {"elastic": 1}})
    p = Plant(P)
    s, v = p.trim_hover(pos=(0, 0, 5.0))
    assert p.outputs(s, v).cable_length - P.cable_length == pytest.approx(0.98 / K_CABLE, rel=1e-9)
    s2 = p.steps(s, v, 10_000)
    assert np.max(np.abs(s2.pos - s.pos)) < 1e-9 and np.max(np.abs(s2.load_pos - s.load_pos)) < 1e-9
    assert p.outputs(s2, v).tension == pytest.approx(0.98, rel=1e-9)
    assert p.events().snatches == 0           # taut from the start: no snatch


def test_too_stiff_an_elastic_cable_is_refused():
    """A cable RK4 at 1 ms cannot integrate (axial frequency above 600 rad/s) is a clear error naming the
    keys, not a blow-up; the same EA on the rigid cable is fine (used only for the equivalent peak)."""
    with pytest.raises(ConfigError, match=r"cable\.ea.*cable\.length.*integration\.dt"):
        PlantParams.from_dict({"cable": {"elastic": 1, "ea": 1e5}}, source="plant.yaml")
    with pytest.raises(ConfigError, match="plant.yaml"):
        PlantParams.from_dict({"cable": {"elastic": 1, "ea": 1e5}}, source="plant.yaml")
    assert PlantParams.from_dict({"cable": {"ea": 1e5}}).cable_ea == 1e5
