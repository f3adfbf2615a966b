"""The commands ArduCopter implements beyond flying (sans-IO, the FakeVehicle behind the router): how each
one's parameters are read (as ArduCopter reads them), which vehicle call it becomes, its ACK, and that a
NaN where ArduCopter needs a number is refused naming the parameter; the yaw and ROI commands; the
message requests of GET_HOME_POSITION and REQUEST_MESSAGE."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

NAN = float("nan")
ACC, DEN, FAIL, UNS = (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED, mav.MAV_RESULT_FAILED,
                       mav.MAV_RESULT_UNSUPPORTED)


def _texts(gcs, n):
    return gcs.texts(n)


@pytest.mark.parametrize("params, call", [
    ((1,), ("calibrate", "gyro")),
    ((0, 0, 1), ("calibrate", "baro")),
    ((0, 0, 0, 0, 2), ("calibrate", "level")),
    ((0, 0, 0, 0, 4), ("calibrate", "accel_simple")),
])
def test_preflight_calibration_dispatch_as_ardupilot(gcs, vehicle, params, call):
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_CALIBRATION, *params).result == ACC
    assert vehicle.calls[-1] == call


def test_preflight_calibration_refusals_name_the_reason(gcs, vehicle):
    n = len(gcs.received)
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 1).result == UNS   # six positions
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 1).result == UNS            # compass
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_CALIBRATION, NAN, 0, 1).result == DEN
    texts = _texts(gcs, n)
    assert "six-position" in texts[0] and "DO_START_MAG_CAL" in texts[1]
    assert texts[2] == "PREFLIGHT_CALIBRATION: param1 is not a number"
    assert not any(c[0] == "calibrate" for c in vehicle.calls)


def test_mag_cal_commands(gcs, vehicle):
    assert gcs.command(mav.MAV_CMD_DO_CANCEL_MAG_CAL).result == ACC       # QGC's "is it supported?" probe
    assert gcs.command(mav.MAV_CMD_DO_START_MAG_CAL, 1, 0, 1, 2.5, 0).result == ACC
    assert vehicle.calls[-1] == ("start_mag_cal", 1.0, False, True, 2.5, False)
    assert gcs.command(mav.MAV_CMD_DO_ACCEPT_MAG_CAL, 0).result == ACC
    assert gcs.command(mav.MAV_CMD_DO_START_MAG_CAL, 0, 0, 1, NAN).result == DEN
    assert vehicle.calls[-1] == ("accept_mag_cal", 0.0)


def test_motor_test_throttle_as_percent_or_pwm(gcs, vehicle):
    assert gcs.command(mav.MAV_CMD_DO_MOTOR_TEST, 2, mav.MOTOR_TEST_THROTTLE_PERCENT, 30, 3, 0).result == ACC
    assert vehicle.calls[-1] == ("motor_test", 2.0, pytest.approx(0.3), 3.0, 0.0)
    # PWM through MOT_PWM_MIN..MAX (1000..2000): 1250 us is a quarter
    assert gcs.command(mav.MAV_CMD_DO_MOTOR_TEST, 1, mav.MOTOR_TEST_THROTTLE_PWM, 1250, 2, 4).result == ACC
    assert vehicle.calls[-1] == ("motor_test", 1.0, pytest.approx(0.25), 2.0, 4.0)
    n = len(gcs.received), len(vehicle.calls)
    assert gcs.command(mav.MAV_CMD_DO_MOTOR_TEST, 1, mav.MOTOR_TEST_THROTTLE_PERCENT, 150, 2).result == FAIL
    assert gcs.command(mav.MAV_CMD_DO_MOTOR_TEST, 1, mav.MOTOR_TEST_THROTTLE_PWM, 2500, 2).result == FAIL
    assert gcs.command(mav.MAV_CMD_DO_MOTOR_TEST, 1, mav.MOTOR_TEST_THROTTLE_PILOT, 0, 2).result == FAIL
    assert gcs.command(mav.MAV_CMD_DO_MOTOR_TEST, 1, 0, NAN, 2).result == DEN
    assert len(vehicle.calls) == n[1]
    texts = _texts(gcs, n[0])
    assert texts == ["Motor Test: throttle 150 % outside 0..100", "Motor Test: PWM 2500 outside 800..2200",
                     "Motor Test: the pilot's throttle pass-through (type 2) is not offered (use a percentage or a PWM)",
                     "DO_MOTOR_TEST: param3 is not a number"]


def test_storage_and_reboot(gcs, vehicle):
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_STORAGE, 2).result == ACC
    assert vehicle.calls[-1] == ("reset_parameters",)
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_STORAGE, 1).result == UNS
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == ACC
    assert vehicle.calls[-1] == ("reboot",)
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 3).result == ACC
    n = len(vehicle.calls)
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 2).result == UNS          # shutdown
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, NAN).result == DEN
    assert len(vehicle.calls) == n
    vehicle.armed = True
    assert gcs.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == FAIL


def test_servo_relay_gripper(gcs, vehicle):
    assert gcs.command(mav.MAV_CMD_DO_SET_SERVO, 9, 1800).result == ACC
    assert vehicle.calls[-1] == ("set_servo", 9, 1800)
    n = len(gcs.received)
    assert gcs.command(mav.MAV_CMD_DO_SET_SERVO, 2, 1800).result == FAIL
    assert _texts(gcs, n) == ["Channel 2 is already in use"]
    assert gcs.command(mav.MAV_CMD_DO_REPEAT_SERVO, 10, 1900, 3, 2.0).result == ACC
    assert vehicle.calls[-1] == ("repeat_servo", 10, 1900, 3, 2.0)
    assert gcs.command(mav.MAV_CMD_DO_SET_RELAY, 1, 1).result == ACC
    assert gcs.command(mav.MAV_CMD_DO_REPEAT_RELAY, 0, 4, 1.5).result == ACC
    assert vehicle.calls[-1] == ("repeat_relay", 0, 4, 1.5)
    assert gcs.command(mav.MAV_CMD_DO_GRIPPER, 1, 0).result == ACC
    assert vehicle.calls[-1] == ("gripper", 0.0)
    assert gcs.command(mav.MAV_CMD_DO_GRIPPER, 1, NAN).result == DEN
    assert gcs.command(mav.MAV_CMD_DO_SET_SERVO, NAN, 1500).result == DEN


def test_condition_yaw_as_ardupilot_reads_it(gcs, vehicle):
    gcs.command(mav.MAV_CMD_CONDITION_YAW, 90, 20, 1, 0)             # heading 90 (east), 20 deg/s, clockwise
    name, yaw, rate, turn, relative = vehicle.calls[-1]
    assert name == "set_yaw" and yaw == pytest.approx(0.0, abs=1e-9) and rate == pytest.approx(math.radians(20))
    assert turn == -1 and not relative                                 # clockwise: negative in ENU
    gcs.command(mav.MAV_CMD_CONDITION_YAW, 45, 0, 0, 1)               # relative, direction 0: clockwise
    assert vehicle.calls[-1][1:] == (pytest.approx(-math.pi / 4), 0.0, 0, True)
    gcs.command(mav.MAV_CMD_CONDITION_YAW, 45, 0, -1, 1)              # relative anticlockwise
    assert vehicle.calls[-1][1] == pytest.approx(math.pi / 4)
    n, calls = len(gcs.received), len(vehicle.calls)
    assert gcs.command(mav.MAV_CMD_CONDITION_YAW, 400, 0, 0, 0).result == FAIL
    assert gcs.command(mav.MAV_CMD_CONDITION_YAW, NAN, 0, 0, 0).result == FAIL
    assert gcs.command(mav.MAV_CMD_CONDITION_YAW, 10, 0, 0, 2).result == FAIL
    assert len(vehicle.calls) == calls
    assert _texts(gcs, n) == ["CONDITION_YAW: angle 400 deg outside 0..360", "CONDITION_YAW: angle is not a number",
                              "CONDITION_YAW: param4 2 must be 0 (absolute) or 1 (relative)"]


def test_roi_commands(gcs, vehicle):
    lat, lon, _ = vehicle.origin.to_geodetic(30.0, -40.0, 0.0)
    for cmd in (mav.MAV_CMD_DO_SET_ROI_LOCATION, mav.MAV_CMD_DO_SET_ROI):
        assert gcs.command(cmd, 0, 0, 0, 0, lat, lon, 10).result == ACC
        assert vehicle.calls[-1][0] == "set_roi"
        assert vehicle.calls[-1][1] == pytest.approx((30.0, -40.0), abs=0.5)    # float32 degrees
    gcs.send(gcs.mav.command_int_encode(1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_SET_ROI_LOCATION,
                                        0, 0, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 10))
    assert gcs.wait_type("COMMAND_ACK", command=mav.MAV_CMD_DO_SET_ROI_LOCATION).result == ACC
    assert vehicle.calls[-1][1] == pytest.approx((30.0, -40.0), abs=0.02)       # degE7: exact
    assert gcs.command(mav.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, 0, 0, 0).result == ACC
    assert vehicle.calls[-1] == ("set_roi", None)                               # the zero location clears it
    assert gcs.command(mav.MAV_CMD_DO_SET_ROI_NONE).result == ACC
    assert vehicle.calls[-1] == ("set_roi", None)
    assert gcs.command(mav.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, NAN, lon, 0).result == DEN
    assert gcs.command(mav.MAV_CMD_DO_SET_ROI, 0, 0, 0, 0, 95.0, lon, 0).result == DEN


def test_land_start_prearm_and_their_reasons(gcs, vehicle):
    n = len(gcs.received)
    assert gcs.command(mav.MAV_CMD_DO_LAND_START).result == FAIL
    assert vehicle.calls[-1] == ("land_start",)
    vehicle.armable = False
    assert gcs.command(mav.MAV_CMD_RUN_PREARM_CHECKS).result == ACC
    gcs.step(n=3)
    assert _texts(gcs, n) == ["Mode change to AUTO RTL failed: No landing sequence found", "PreArm: not ready"]


def test_home_position_and_message_interval_on_request(gcs, vehicle):
    n = len(gcs.received)
    assert gcs.command(mav.MAV_CMD_GET_HOME_POSITION).result == ACC
    gcs.step()
    got = [m.get_type() for m in gcs.received[n:]]
    assert "HOME_POSITION" in got and "GPS_GLOBAL_ORIGIN" in got
    origin = next(m for m in gcs.received[n:] if m.get_type() == "GPS_GLOBAL_ORIGIN")
    assert (origin.latitude, origin.longitude) == (round(vehicle.origin.lat0 * 1e7), round(vehicle.origin.lon0 * 1e7))
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION).result == ACC
    assert gcs.wait_type("HOME_POSITION", timeout=0.1) is not None
    # MESSAGE_INTERVAL of param2's message (ATTITUDE streams at 10 Hz by default)
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
                       mav.MAVLINK_MSG_ID_ATTITUDE).result == ACC
    mi = gcs.wait_type("MESSAGE_INTERVAL", timeout=0.1)
    assert (mi.message_id, mi.interval_us) == (mav.MAVLINK_MSG_ID_ATTITUDE, 100000)
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_MESSAGE_INTERVAL, 31337).result == UNS


@pytest.mark.parametrize("cmd, params, text", [
    (mav.MAV_CMD_MISSION_START, (NAN,), "MISSION_START: param1/param2 (first/last item) is not a number"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_ATTITUDE, NAN),
     "SET_MESSAGE_INTERVAL: param2 (interval) is not a number"),
    (mav.MAV_CMD_DO_CHANGE_SPEED, (1, NAN), "Invalid speed"),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, (NAN,), "Invalid mission item"),
])
def test_nan_where_ardupilot_needs_a_number_is_refused_with_the_reason(gcs, vehicle, cmd, params, text):
    n, calls = len(gcs.received), len(vehicle.calls)
    assert gcs.command(cmd, *params).result == DEN
    assert gcs.texts(n) == [text] and len(vehicle.calls) == calls
