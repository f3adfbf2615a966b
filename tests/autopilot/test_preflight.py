"""What a GCS does with the whole vehicle on the ground (autopilot.sitl.build_vehicle, sim time): the
motor test really spins one motor and ends, the calibrations store what ArduPilot stores, the compass
calibration runs to SUCCESS and stores its offsets, the parameter reset leaves the values in force until
the restart, the pre-arm checks say why."""
from __future__ import annotations

import json

import pytest

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle, restart


def _texts(v):
    return [e.text for e in v.drain_events() if e.kind == "statustext"]


@pytest.fixture
def v():
    veh = build_vehicle(controller="pid", seed=5)
    veh.advance(1.0)
    veh.drain_events()
    return veh


def test_motor_test_spins_one_motor_then_finishes(v):
    vbat = float(v.truth.battery_voltage)
    assert v.motor_test(3, 0.4, 2.0, 0).ok
    v.advance(1.0)
    tel = v.telemetry()
    assert tel.armed                                        # HEARTBEAT armed, as ArduCopter's motors are
    assert tel.motor_voltages[2] == pytest.approx(0.4 * vbat, rel=0.05)
    assert [tel.motor_voltages[i] for i in (0, 1, 3)] == [0.0, 0.0, 0.0]
    rot = v.loop.state.rotor_speeds
    assert rot[2] > 100.0 and max(rot[0], rot[1], rot[3]) == 0.0     # the plant spins that rotor only
    assert v.landed and not v.armed
    assert "starting motor test" in _texts(v)
    r = v.arm()
    assert not r.ok and "motor test" in r.reason
    v.advance(1.5)
    assert "finished motor test" in _texts(v)
    tel = v.telemetry()
    assert not tel.armed and tel.motor_voltages == (0.0,) * 4


def test_motor_test_sequence_pauses_between_motors(v):
    assert v.motor_test(1, 0.3, 1.0, 2).ok
    v.advance(0.5)
    assert v.truth.motor_voltages[0] > 0 and v.truth.motor_voltages[1] == 0
    v.advance(0.8)                                          # 1.3 s: the pause (half the time)
    assert max(v.truth.motor_voltages) == 0.0 and v.motor_testing
    v.advance(0.5)                                          # 1.8 s: motor 2
    assert v.truth.motor_voltages[1] > 0 and v.truth.motor_voltages[0] == 0
    v.advance(1.0)
    assert not v.motor_testing


def test_motor_test_refusals(v):
    assert v.motor_test(5, 0.3, 1, 0).reason == "Motor Test: motor 5 is not 1..4"
    assert "outside 0..100" in v.motor_test(1, 1.5, 1, 0).reason
    assert v.motor_test(1, float("nan"), 1, 0).reason == "Motor Test: a parameter is not a number"
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    assert v.motor_test(1, 0.3, 1, 0).reason == "Must be disarmed for motor test"


def test_level_and_simple_accel_calibrations_store_what_ardupilot_stores(v):
    v.params.set("AHRS_TRIM_X", 0.05)
    assert v.calibrate("level").ok
    assert abs(v.params["AHRS_TRIM_X"]) < 1e-3 and abs(v.params["AHRS_TRIM_Y"]) < 1e-3
    assert any(t.startswith("Trim OK: roll=") and t.endswith("yaw=0.00") for t in _texts(v))
    assert v.params["INS_ACCSCAL_X"] == pytest.approx(1.001)       # SITL's values until calibrated
    assert v.calibrate("accel_simple").ok
    for a in "XYZ":
        assert v.params[f"INS_ACCSCAL_{a}"] == 1.0 and abs(v.params[f"INS_ACCOFFS_{a}"]) < 0.05
    assert v.calibrate("baro").ok
    assert _texts(v) == ["Updating barometer calibration", "Barometer calibration complete"]
    assert v.calibrate("gyro").ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    r = v.calibrate("level")
    assert not r.ok and r.code == "temporarily_rejected" and "disarm" in r.reason


def test_compass_calibration_runs_to_success_and_accept_stores_the_offsets(v):
    for a in "XYZ":
        v.params.set(f"COMPASS_OFS_{a}", 0.0)
    assert v.start_mag_cal(0, False, False, 1.0, False).ok
    v.advance(0.5)
    (s,) = v.telemetry().mag_cal
    assert s.status == "waiting_to_start" and s.completion_pct == 0
    pct = []
    for _ in range(14):
        v.advance(1.0)
        pct.append(v.telemetry().mag_cal[0].completion_pct)
    assert pct == sorted(pct) and pct[-1] == 100.0
    (s,) = v.telemetry().mag_cal
    assert s.status == "success" and s.offsets == (5.0, 13.0, -18.0) and not s.autosaved
    assert v.params["COMPASS_OFS_X"] == 0.0                        # not stored until accepted
    assert v.accept_mag_cal(0).ok
    assert (v.params["COMPASS_OFS_X"], v.params["COMPASS_OFS_Y"], v.params["COMPASS_OFS_Z"]) == (5.0, 13.0, -18.0)
    v.advance(0.1)
    assert v.telemetry().mag_cal == ()
    # autosave stores it at once; a cancel stops it; armed it is refused; compass 2 does not exist
    assert v.start_mag_cal(1, False, True, 0.0, False).ok
    v.advance(13.0)
    assert v.telemetry().mag_cal[0].autosaved
    assert v.cancel_mag_cal(0).ok
    v.advance(0.1)
    assert v.telemetry().mag_cal == ()
    assert "compass 0 only" in v.start_mag_cal(2, False, True, 0, False).reason
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    assert v.start_mag_cal(0, False, True, 0, False).reason == "Disarm to allow compass calibration"


def test_prearm_checks_say_why(v):
    fresh = build_vehicle(controller="pid", seed=5)
    assert fresh.run_prearm_checks().ok                            # ACCEPTED either way (ArduCopter)
    assert _texts(fresh) == ["PreArm: waiting for the estimator to converge"]
    assert v.run_prearm_checks().ok and _texts(v) == []
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    assert not v.run_prearm_checks().ok


def test_parameter_reset_takes_effect_at_the_restart(tmp_path):
    v = build_vehicle(controller="pid", seed=5, state_dir=tmp_path)
    v.params.set("WPNAV_SPEED", 700)
    v.params.set("SENS_LATENCY", 3)                              # read at start
    assert v.reboot().code == "unsupported"                      # nothing here can rebuild it
    assert v.reset_parameters().ok
    assert "All parameters reset, reboot board" in _texts(v)
    assert v.params["WPNAV_SPEED"] == 700                        # in force until the restart
    assert json.loads((tmp_path / "params.json").read_text()) == {}
    v.params.set("RTL_ALT", 1500)                                # set after the reset: kept
    v.can_reboot = True
    assert v.reboot().ok and v.reboot_requested
    new = restart(v, lambda stored: build_vehicle(controller="pid", seed=5, state_dir=tmp_path, stored=stored))
    latency = v.params.definition("SENS_LATENCY").default
    assert new.params["WPNAV_SPEED"] == 300 and new.params["SENS_LATENCY"] == latency != 3
    assert new.params["RTL_ALT"] == 1500


def test_a_restart_without_a_state_dir_keeps_what_a_board_keeps():
    v = build_vehicle(controller="pid", seed=5)
    v.params.set("SENS_LATENCY", 2)
    new = restart(v, lambda stored: build_vehicle(controller="pid", seed=5, stored=stored))
    assert new.params["SENS_LATENCY"] == 2 and new.loop.sensors.cfg.latency == 2
    v.reset_parameters()
    new = restart(v, lambda stored: build_vehicle(controller="pid", seed=5, stored=stored))
    assert new.params["SENS_LATENCY"] == v.params.definition("SENS_LATENCY").default != 2
