"""Fault injection (autopilot.faults): ArduPilot's SIM_* rows (names, units, ranges), what a change does
at once to the plant, the sensors and the navigation filter, the world rows starting at the
configuration's, the one table of named faults, the RC receiver's hook."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.faults import FAULTS, SIM_PARAMS, fault_params, rc_signal, wind_law
from autopilot.modes import Mode
from autopilot.params import ParamError, ParamStore
from autopilot.sitl import build_vehicle
from physics.layout import P
from physics.schema import ConfigError


def test_the_rows_are_arducopters_names_units_and_ranges():
    rows = {d.name: d for d in SIM_PARAMS}
    want = {"SIM_WIND_SPD": "m/s", "SIM_WIND_DIR": "deg", "SIM_WIND_TURB": "m/s", "SIM_WIND_DIR_Z": "deg",
            "SIM_GPS_DISABLE": "", "SIM_GPS_GLITCH_X": "deg", "SIM_GPS_GLITCH_Y": "deg", "SIM_GPS_GLITCH_Z": "m",
            "SIM_GPS_NUMSATS": "", "SIM_BATT_VOLTAGE": "V", "SIM_BATT_CAP_AH": "Ah", "SIM_ENGINE_FAIL": "",
            "SIM_ENGINE_MUL": "", "SIM_RC_FAIL": "", "SIM_BARO_DISABLE": "", "SIM_BARO_DRIFT": "m/s",
            "SIM_MAG1_FAIL": "", "SIM_ACC1_RND": "m/s/s", "SIM_GYR1_RND": "deg/s", "SIM_CURR_SPD": "m/s",
            "SIM_CURR_DIR": "deg", "SIM_SLNG_SNAG": "N", "SIM_SLNG_BREAK": "", "SIM_SLNG_CLOG": ""}
    for name, units in want.items():
        assert rows[name].units == units, name
    assert (rows["SIM_ENGINE_MUL"].min, rows["SIM_ENGINE_MUL"].max) == (0, 1)
    assert (rows["SIM_RC_FAIL"].min, rows["SIM_RC_FAIL"].max) == (0, 2)
    assert rows["SIM_GPS_NUMSATS"].default == 10 and rows["SIM_WIND_DIR"].default == 180
    assert "SIM_SPEEDUP" in ParamStore()             # (the existing row)


def test_a_value_out_of_range_is_refused_with_its_range():
    p = ParamStore()
    with pytest.raises(ParamError, match=r"SIM_WIND_SPD: 80 outside \[0, 50\] m/s"):
        p.set("SIM_WIND_SPD", 80, persist=False)
    with pytest.raises(ParamError, match=r"SIM_SLNG_CLOG: 1.5 outside \[0, 1\]"):
        p.set("SIM_SLNG_CLOG", 1.5, persist=False)
    assert p["SIM_WIND_SPD"] == 0 and p["SIM_SLNG_CLOG"] == 0


@pytest.mark.parametrize("frm,vel", [(270.0, (8.0, 0.0, 0.0)), (180.0, (0.0, 8.0, 0.0)), (0.0, (0.0, -8.0, 0.0)),
                                     (90.0, (-8.0, 0.0, 0.0))])
def test_sim_wind_dir_is_where_the_wind_comes_from(frm, vel):
    p = ParamStore(overrides={"SIM_WIND_SPD": 8, "SIM_WIND_DIR": frm})
    assert np.allclose(wind_law(p).velocity(0.0), vel, atol=1e-9)
    up = ParamStore(overrides={"SIM_WIND_SPD": 8, "SIM_WIND_DIR_Z": 90})
    assert np.allclose(wind_law(up).velocity(0.0), (0.0, 0.0, 8.0), atol=1e-9)


def test_sim_wind_turb_is_a_gust_of_that_rms():
    p = ParamStore(overrides={"SIM_WIND_SPD": 5, "SIM_WIND_TURB": 2})
    law = wind_law(p, (0.1, 1.2, 2.3))
    ts = np.arange(0.0, 2000.0, 0.05)
    speed = np.array([np.linalg.norm(law.velocity(t)) for t in ts])
    assert speed.mean() == pytest.approx(5.0, abs=0.1)
    assert speed.std() == pytest.approx(2.0, rel=0.05)


def test_the_world_rows_start_at_the_configurations(tmp_path):
    v = build_vehicle(seed=0)                      # calm air, the thesis' current (0.7 m/s to azimuth 30 deg)
    p = v.params
    assert p["SIM_WIND_SPD"] == 0 and p["SIM_CURR_SPD"] == pytest.approx(0.7)
    assert p["SIM_CURR_DIR"] == pytest.approx(240.0)   # comes from 240 deg true = goes to azimuth 30 deg ENU
    assert p["SIM_BATT_VOLTAGE"] == pytest.approx(12.6) and p["SIM_BATT_CAP_AH"] == pytest.approx(2.2)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("environment: {preset: thesis}\nparams: {SIM_CURR_SPD: 0.2}\n")
    w = build_vehicle(seed=0, config_path=cfg)
    assert w.params["SIM_WIND_SPD"] == pytest.approx(3.5) and w.params["SIM_WIND_DIR_Z"] == pytest.approx(45.0)
    assert w.params["SIM_CURR_SPD"] == pytest.approx(0.2)         # the configuration's params win ...
    assert w.loop.plant.environment.current.speed == pytest.approx(0.2)   # ... and act at start
    assert w.loop.plant.environment.wind.speed == pytest.approx(3.5)      # the rest is the config's law


def test_a_change_acts_on_the_plant_at_once():
    v = build_vehicle(seed=0)
    plant = v.loop.plant
    v.params.set("SIM_WIND_SPD", 8, persist=False)
    v.params.set("SIM_WIND_DIR", 270, persist=False)
    v.advance(0.1)
    assert np.allclose(v.truth.wind, (8.0, 0.0, 0.0), atol=1e-9)
    assert np.allclose(v.telemetry().wind_enu, (8.0, 0.0, 0.0), atol=1e-9)
    v.params.set("SIM_CURR_SPD", 0.0, persist=False)
    assert plant.environment.current.speed == 0.0
    v.params.set("SIM_SLNG_CLOG", 0.75, persist=False)
    assert plant.kernel_vectors[0][P.FILL_MUL] == pytest.approx(0.25)
    v.params.set("SIM_BATT_VOLTAGE", 11.0, persist=False)
    v.advance(0.1)
    assert v.truth.battery_voltage == pytest.approx(11.0, abs=0.01)   # disarmed: no load
    v.params.set("SIM_SLNG_SNAG", 15, persist=False)
    v.advance(0.1)
    assert plant.snagged                            # (the canister lies on the grass: caught at once)
    v.params.set("SIM_SLNG_SNAG", 0, persist=False)
    assert not plant.snagged
    v.params.set("SIM_SLNG_BREAK", 1, persist=False)
    assert plant.load_released


@pytest.mark.parametrize("mask,ours", [(1, 2), (2, 4), (4, 1), (8, 3)])
def test_sim_engine_fail_is_a_mask_of_arducopters_outputs(mask, ours):
    """ArduPilot's QUAD-PLUS outputs 1..4 drive motors right, left, front, rear: ours 2, 4, 1, 3."""
    v = build_vehicle(seed=0)
    v.params.set("SIM_ENGINE_MUL", 0.3, persist=False)
    v.params.set("SIM_ENGINE_FAIL", mask, persist=False)
    muls = v.loop.plant.motor_multipliers
    assert muls[ours - 1] == pytest.approx(0.3) and sum(m == 1.0 for m in muls) == 3
    v.params.set("SIM_ENGINE_FAIL", 0, persist=False)
    assert v.loop.plant.motor_multipliers == (1.0, 1.0, 1.0, 1.0)


def test_a_glitch_in_degrees_is_the_gps_offset_in_metres():
    v = build_vehicle(seed=0)
    v.params.set("SIM_GPS_GLITCH_X", 0.001, persist=False)
    e, n, u = v.faults.nav.glitch
    assert n == pytest.approx(111.2, abs=0.5)         # (a degree of latitude at 51.5 N: 111.2 km)
    assert abs(e) < 0.01 and abs(u) < 0.01
    v.params.set("SIM_GPS_GLITCH_X", 0.0, persist=False)
    assert v.faults.nav.glitch == (0.0, 0.0, 0.0)
    v.params.set("SIM_GPS_GLITCH_Y", 0.001, persist=False)      # a longitude degree: cos(lat) as long
    v.params.set("SIM_GPS_GLITCH_Z", -20.0, persist=False)
    e, n, u = v.faults.nav.glitch
    assert e == pytest.approx(111.32 * math.cos(math.radians(v.origin.lat0)), abs=0.5)
    assert abs(n) < 0.05 and u == pytest.approx(-20.0, abs=0.01)


def test_the_noise_rows_reach_the_sensors():
    v = build_vehicle(seed=0)
    base = v.loop.sensors.cfg
    v.params.set("SIM_GYR1_RND", 2.0, persist=False)
    assert v.loop.sensors.cfg.gyro_noise == pytest.approx(math.hypot(base.gyro_noise, math.radians(2.0)))
    v.params.set("SIM_GPS_HDOP", 2.42, persist=False)
    assert v.loop.sensors.cfg.pos_noise == pytest.approx(base.pos_noise * 2.0)
    assert v.faults.accel_offset(1.0) is None
    v.params.set("SIM_ACC1_RND", 3.0, persist=False)
    a, b = v.faults.accel_offset(1.0), v.faults.accel_offset(1.0)
    assert a == b and a != v.faults.accel_offset(1.001)              # a function of the time alone
    offs = np.array([v.faults.accel_offset(t / 1000.0) for t in range(2000)])
    assert offs.std() == pytest.approx(3.0, rel=0.1)


def test_the_named_faults_are_the_rows_they_set():
    p = ParamStore()
    assert fault_params("gps", "off", p) == {"SIM_GPS_DISABLE": 1}
    assert fault_params("gps", "on", p) == {"SIM_GPS_DISABLE": 0}
    assert fault_params("wind", {"speed": 8, "direction": 270}, p) == {"SIM_WIND_SPD": 8.0, "SIM_WIND_DIR": 270.0}
    assert fault_params("motor", {"motor": 3, "thrust": 0.5}, p) == {"SIM_ENGINE_FAIL": 4, "SIM_ENGINE_MUL": 0.5}
    assert fault_params("motor", 0, p) == {"SIM_ENGINE_FAIL": 15, "SIM_ENGINE_MUL": 0.0}
    assert fault_params("cable", "break", p) == {"SIM_SLNG_BREAK": 1}
    assert fault_params("set", {"BATT_LOW_VOLT": 11}, p) == {"BATT_LOW_VOLT": 11.0}
    for name, value, why in (("gpss", "off", "unknown fault 'gpss'"), ("gps", "maybe", "must be one of off, on"),
                             ("wind", {"sped": 3}, "unknown key 'sped'"), ("motor", 7, "motor must be 1..4"),
                             ("clog", 2, r"SIM_SLNG_CLOG: 2 outside \[0, 1\]"),
                             ("set", {"NOPE": 1}, "unknown parameter 'NOPE'")):
        with pytest.raises(ConfigError, match=why):
            fault_params(name, value, p)
    assert set(FAULTS) >= {"gps", "gps_glitch", "wind", "current", "battery", "motor", "rc", "baro", "compass",
                           "imu_noise", "snag", "cable", "clog"}


def test_sim_rc_fail_is_what_the_receiver_reads_and_trips_the_radio_failsafe():
    """SIM_RC_FAIL as ArduPilot SITL's: 1 the receiver has no pulses (the radio failsafe: RTL), 2 every
    channel neutral with the throttle at 950 us (under FS_THR_VALUE: the throttle failsafe), 0 back."""
    for kind, why in ((1, "Radio Failsafe"), (2, "Radio Failsafe")):
        v = build_vehicle(seed=0)
        v.advance(1.0)
        pulses = tuple(v.rc_pulses)
        assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok
        v.advance(8.0)
        v.drain_events()
        v.params.set("SIM_RC_FAIL", kind, persist=False)
        v.advance(2.0)
        texts = [e.text for e in v.drain_events() if e.text]
        assert v.mode == Mode.RTL and any(t.startswith(why) for t in texts), (kind, texts)
        if kind == 1:
            assert tuple(v.rc_pulses) == pulses                # (a receiver without pulses: the last ones held)
        else:
            neutral = rc_signal(pulses, 2)
            assert tuple(v.rc_pulses) == pytest.approx(neutral) and neutral[2] == pytest.approx(950e-6)
        v.params.set("SIM_RC_FAIL", 0, persist=False)
        v.advance(1.0)
        assert tuple(v.rc_pulses) == pytest.approx(pulses)
        assert any("Radio Failsafe Cleared" in (e.text or "") for e in v.drain_events())


def test_the_fault_log_goes_into_the_flight_report():
    v = build_vehicle(seed=0)
    v.advance(1.0)
    assert v.inject_fault("wind", {"speed": 4}, "test").ok
    r = v.inject_fault("wind", {"speed": 400}, "test")
    assert not r.ok and "outside [0, 50] m/s" in r.reason
    log = v.faults.summary()["faults"]
    assert log[-1]["param"] == "SIM_WIND_SPD" and log[-1]["value"] == 4.0 and log[-1]["by"] == "test"
