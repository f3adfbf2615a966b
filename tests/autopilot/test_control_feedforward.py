"""Each controller as its authors meant it (issue 11): the PD-ADRC's reference-rate feed-forward, the
PID's rate limit (the same CTRL_RATE_*_MAX as the PD-ADRC's x2d), the weight feed-forward from the
canister's depth sensor (apparent weight = weight - buoyancy). Sim time only, seeded generators."""
import numpy as np
import pytest

from autopilot.control import SensorConfig, Sensors
from flight_util import HOME, Setpoint, make
from physics import Environment, Plant, PlantParams, box_water


def _descent(kind, **over):
    """A 1 m minimum-jerk descent over 4 s with its velocity and acceleration as feed-forward: the
    largest altitude error behind the moving reference (m) while it moves."""
    h = make(kind, **over)

    def ref(t):
        s = min(max(t / 4.0, 0.0), 1.0)
        z = HOME[2] - (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
        vz = -(30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / 4.0
        az = -(60 * s - 180 * s ** 2 + 120 * s ** 3) / 16.0
        return np.array([0.0, 0.0, z]), np.array([0.0, 0.0, vz]), np.array([0.0, 0.0, az])

    def sp(t):
        p, v, a = ref(t)
        return Setpoint(pos=p, vel=v, acc=a)
    r = h.run(sp, 4.0, record=5)
    zr = np.array([ref(t)[0][2] for t in r["t"]])
    return float(np.abs(r["pos"][:, 2] - zr).max())


@pytest.mark.parametrize("kind", ["PID", "ADRC"])
def test_moving_reference_is_followed_without_lag(kind):
    assert _descent(kind) < 0.01


def test_adrc_without_rate_feed_forward_lags_by_vz_over_k2():
    lag = _descent("ADRC", ADRC_VFF=0.0)
    assert lag > 0.03                            # ~ v_max / k2 = 0.47 / k2 without it
    assert lag > 5 * _descent("ADRC")


@pytest.mark.parametrize("kind", ["PID", "ADRC"])
def test_rate_limit_bounds_the_attitude_rate(kind):
    """A 0.4 rad attitude step in attitude mode: with CTRL_RATE_RP_MAX = 0.4 rad/s the roll rate peaks
    near the limit, well below its unlimited peak, and the step is still reached."""
    peaks = []
    for lim in (0.4, 20.0):
        h = make(kind, CTRL_RATE_RP_MAX=lim)
        r = h.run(lambda t: Setpoint(pos=HOME, attitude=(0.4, 0.0)), 4.0, record=1)
        peaks.append(np.abs(r["omega"][:, 0]).max())
        assert abs(r["euler"][-1, 0] - 0.4) < 0.02
    assert peaks[0] < 0.6 and peaks[0] < 0.75 * peaks[1]


def test_depth_sensor_gives_the_apparent_weight_of_a_submerged_canister():
    p = PlantParams.from_seed()
    pool = box_water(-50, 50, -50, 50, surface_z=1.75, bottom_z=-10.0)
    plant = Plant(p, Environment(water=(pool,)))
    s0, _ = plant.trim_hover(tuple(HOME), fill_volume=p.canister_volume)
    est = Sensors(plant, SensorConfig.ideal()).measure(s0)
    m = p.canister_mass + p.water_density * p.canister_volume
    assert est.payload_mass == pytest.approx(m)
    buoy = p.water_density * p.canister_volume * p.vehicle_gravity
    assert est.load_weight == pytest.approx(m * p.vehicle_gravity - buoy, rel=1e-6)
    assert 0.8 < est.load_weight < 1.2           # N, not the 6 N of the canister in air
