"""Control-loop rate checks and tick semantics; the sensors step; the parameter section."""
import numpy as np
import pytest

from autopilot.control import CascadePID, PDADRC, SensorConfig, Sensors, Setpoint, SwitchingController
from autopilot.control.params import CONTROL_PARAMS, gains
from autopilot.loop import ControlLoop, RateError, check_rates
from autopilot.params import ParamStore, all_params
from physics import Plant, PlantParams


def test_rate_ratio_checked_at_start_up():
    assert check_rates(1000, 500) == 2
    assert check_rates(1000, 1000) == 1
    assert check_rates(1000, 250) == 4
    for bad in (300, 400, 1500, 0, -5):
        with pytest.raises(RateError):
            check_rates(1000, bad)
    plant = Plant(PlantParams.from_seed())
    with pytest.raises(RateError, match="integer divisor"):
        ControlLoop(plant, CascadePID(), Sensors(plant), physics_hz=1000, control_hz=300)
    with pytest.raises(RateError, match="plant step"):
        ControlLoop(plant, CascadePID(), Sensors(plant), physics_hz=2000, control_hz=500)


def test_tick_holds_voltages_over_the_physics_steps():
    plant = Plant(PlantParams.from_seed())
    h = ControlLoop(plant, PDADRC(), Sensors(plant), control_hz=250)
    s0 = h.state
    h.tick(Setpoint(pos=np.array([0.2, 0.0, 2.0])))
    assert h.t == pytest.approx(s0.t + 0.004)
    ref = plant.steps(s0, h.last_output.voltages, 4)      # the same zero-order hold, by hand
    assert np.allclose(ref.as_array(), h.state.as_array())
    assert h.estimate.t == pytest.approx(s0.t)


def test_run_records_arrays():
    plant = Plant(PlantParams.from_seed())
    h = ControlLoop(plant, CascadePID(), Sensors(plant))
    rec = h.run(lambda t: Setpoint(pos=np.array([0.0, 0.0, 2.0])), 0.1, record=5)
    assert rec["pos"].shape == (11, 3) and rec["volts"].shape == (11, 4) and rec["t"][-1] == pytest.approx(0.1)
    assert np.all(np.isfinite(rec["tension"])) and rec["tension"][0] == pytest.approx(0.98, rel=1e-6)


def test_ideal_sensors_are_truth_and_noisy_ones_are_seeded():
    plant = Plant(PlantParams.from_seed())
    s, v = plant.trim_hover((1.0, 2.0, 3.0), yaw=0.3)
    e = Sensors(plant).measure(s, v)
    assert np.array_equal(e.pos, s.pos) and np.array_equal(e.euler, s.euler) and e.t == s.t
    assert e.battery_voltage == pytest.approx(plant.outputs(s, v).battery_voltage)
    assert e.payload_mass == pytest.approx(0.1)
    cfg = SensorConfig.from_params()
    a = Sensors(plant, cfg, np.random.default_rng(5)).measure(s, v)
    b = Sensors(plant, cfg, np.random.default_rng(5)).measure(s, v)
    c = Sensors(plant, cfg, np.random.default_rng(6)).measure(s, v)
    assert np.array_equal(a.pos, b.pos) and not np.array_equal(a.pos, c.pos)
    assert 0 < np.abs(a.pos - s.pos).max() < 0.1


def test_sensor_latency_in_ticks():
    plant = Plant(PlantParams.from_seed())
    sens = Sensors(plant, SensorConfig(latency=3))
    s, v = plant.trim_hover()
    ts = []
    for k in range(6):
        ts.append(sens.measure(s.replace(t=k * 0.002), v).t)
    assert ts == pytest.approx([0, 0, 0, 0, 0.002, 0.004])


def test_parameter_section():
    names = [d.name for d in CONTROL_PARAMS]
    assert all(len(n) <= 16 for n in names) and len(set(names)) == len(names)
    table = {d.name for d in all_params()}          # no clash with the other sections
    assert set(names) <= table
    for d in CONTROL_PARAMS:
        assert d.units is not None and d.description
    g = gains({"PID_P_ROLL": 2.0, "ANGLE_MAX": 4500})
    assert g["PID_P_ROLL"] == 2.0 and g["max_tilt"] == pytest.approx(np.radians(45))


def test_ctrl_type_parameter_selects_and_switches():
    store = ParamStore()
    store.set("CTRL_TYPE", 0, persist=False)
    sc = SwitchingController(params=store)
    assert sc.name == "PID"
    plant = Plant(PlantParams.from_seed())
    h = ControlLoop(plant, sc, Sensors(plant))
    h.tick(Setpoint(pos=np.array([0, 0, 2.0])))
    store.set("CTRL_TYPE", 1, persist=False)
    h.tick(Setpoint(pos=np.array([0, 0, 2.0])))
    assert sc.name == "ADRC" and sc.switches[-1][1] == "ADRC"
    store.set("ADRC_K1_RP", 30.0, persist=False)        # live gain change
    assert sc.ctrls[1].k1[0] == 30.0


def test_reset_holds_the_given_voltages_and_restarts_bumpless():
    plant = Plant(PlantParams.from_seed())
    h = ControlLoop(plant, CascadePID(), Sensors(plant))
    s0, v0 = plant.trim_hover((0.0, 0.0, 3.0))
    h.reset(s0, volts=v0 * 0.9)
    assert np.array_equal(h.volts, v0 * 0.9) and h.last_output is None and h.t == s0.t
    # the estimate's battery voltage is the plant's under the held voltages
    assert h.estimate.battery_voltage == pytest.approx(plant.outputs(s0, v0 * 0.9).battery_voltage)
    h.tick(Setpoint(pos=np.array([0.0, 0.0, 3.0])))
    U = h.last_output.U                          # first output: the hover trim of the current mass
    assert U[0] == pytest.approx((plant.params.vehicle_mass + 0.1) * plant.params.vehicle_gravity)
    assert np.allclose(U[1:], 0.0)
    held = h.volts
    assert not np.array_equal(held, v0 * 0.9)
    h.reset(s0)                                  # no volts: the ones held so far
    assert np.array_equal(h.volts, held)


def test_estimate_is_a_read_only_snapshot():
    plant = Plant(PlantParams.from_seed())
    h = ControlLoop(plant, PDADRC(), Sensors(plant))
    e = h.estimate
    p0 = e.pos.copy()
    with pytest.raises(ValueError):
        e.pos[0] = 5.0
    h.tick(Setpoint(pos=np.array([1.0, 0.0, 2.0])))
    h.tick(Setpoint(pos=np.array([1.0, 0.0, 2.0])))
    assert np.array_equal(e.pos, p0) and h.estimate.t > e.t     # the old one did not move


def test_vehicle_ticks_motors_off_and_idle():
    from autopilot.navigator import TargetShaper

    plant = Plant(PlantParams.from_seed())
    h = ControlLoop(plant, CascadePID(), Sensors(plant), state=plant.on_ground())
    sh = TargetShaper(h.estimate.pos)
    kw = dict(shaper=sh, speeds=(5.0, 2.5, 1.5, 1.0), swing=0.0, yaw=None, yaw_rate=None, alt_hold=False)
    h.fly(10, armed=False, idle=True, idle_volts=1.2, **kw)
    assert h.last_output is None and np.all(h.volts == 0.0) and h.t == pytest.approx(0.02)
    h.fly(10, armed=True, idle=True, idle_volts=1.2, **kw)
    assert h.last_output is None and np.all(h.volts == 1.2) and h.state.landed
    sh.set_goal(h.estimate.pos + np.array([0.0, 0.0, 1.0]))
    h.fly(10, armed=True, idle=False, idle_volts=1.2, **kw)      # flying: the controller runs
    assert h.last_output is not None and h.volts.mean() > 1.2
    assert sh.pos[2] > h.estimate.pos[2]                           # the shaper moved towards the goal
