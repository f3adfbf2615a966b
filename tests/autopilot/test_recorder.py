"""The flight recorder's figures of the flight report (autopilot.recorder): station keeping during the
fill is the error from the commanded sample point, not the spread about the quad's own mean position
(issue 31: a quad holding steadily 1.28 cm off the point reported 0.24 cm)."""
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from autopilot.recorder import FlightRecorder


def _vehicle(t, pos, goal, phase):
    st = NS(pos=np.array(pos, float), vel=np.zeros(3), landed=False)
    tr = NS(load_pos=np.array(pos, float) - [0, 0, 0.3], cable_angle=0.0, tension=1.0, taut=True, fill_ml=10.0 * t,
            submerged_fraction=1.0 if phase == "fill" else 0.0, battery_voltage=12.0, battery_current=10.0,
            energy_drawn_wh=0.0, charge_drawn_mah=0.0, load_on_ground=False)
    return NS(time_s=t, loop=NS(state=st), truth=tr, armed=True, executor=NS(sample_phase=phase),
              flight=NS(phase="auto"), mode=NS(value="AUTO"), failsafes=set(), shaper=NS(goal=np.array(goal, float)))


def _fly(offset_of_t):
    """10 s approaching, 20 s filling over the sample point (3, 4) with the quad at ``offset_of_t(t)``
    from it, 5 s climbing out; 10 Hz."""
    rec, goal = FlightRecorder(10.0), np.array([3.0, 4.0, 0.25])
    for k in range(351):
        t = 0.1 * k
        phase = "approach" if t < 10 else ("fill" if t < 30 else "ascend")
        dx, dy = offset_of_t(t) if phase == "fill" else (0.0, 0.0)
        rec.sample(_vehicle(t, goal + [dx, dy, 0.0], goal, phase))
    return rec.summary()


def test_a_steady_offset_from_the_sample_point_is_the_station_keeping_error():
    s = _fly(lambda t: (0.0128, 0.0))
    assert s["fill_station_rms_m"] == pytest.approx(0.0128, rel=1e-9)
    assert s["fill_station_max_m"] == pytest.approx(0.0128, rel=1e-9)
    assert s["fill_station_spread_m"] == pytest.approx(0.0, abs=1e-12)     # what the report said before


def test_a_circle_about_the_point_has_its_radius_as_error_and_as_spread():
    s = _fly(lambda t: (0.02 * math.cos(t), 0.02 * math.sin(t)))
    assert s["fill_station_rms_m"] == pytest.approx(0.02, rel=1e-9)
    assert s["fill_station_spread_m"] == pytest.approx(0.02, rel=0.02)
