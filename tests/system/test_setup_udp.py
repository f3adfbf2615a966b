"""Vehicle setup over real UDP with pymavlink against `slung-sitl run`, as QGroundControl's pages drive it:
the compass calibration (QGC's probe DO_CANCEL_MAG_CAL, DO_START_MAG_CAL with autosave, MAG_CAL_PROGRESS
to the end, MAG_CAL_REPORT SUCCESS, COMPASS_OFS_* stored), the level calibration, the motor test
(SERVO_OUTPUT_RAW shows the one motor, the HEARTBEAT says armed, then "finished motor test") and the
gripper letting the canister go in flight (its own GLOBAL_POSITION_INT falls to the ground)."""
from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

L = mavutil.mavlink


class Gcs:
    def __init__(self, url):
        self.m = mavutil.mavlink_connection(url, source_system=255, source_component=190)
        assert self.m.wait_heartbeat(timeout=20) is not None
        self.texts: list[str] = []

    def recv(self, types, timeout=5.0, cond=lambda m: True):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.m.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            msg = self.m.recv_match(blocking=True, timeout=0.2)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                self.texts.append(msg.text)
            if msg.get_type() in types and cond(msg):
                return msg
        return None

    def command(self, cmd, *p):
        p = list(p) + [0.0] * (7 - len(p))
        self.m.mav.command_long_send(1, 1, cmd, 0, *p)
        a = self.recv({"COMMAND_ACK"}, 10, lambda a: a.command == cmd)
        assert a is not None, f"no ACK of {cmd}"
        return a.result

    def param(self, name, value=None):
        if value is not None:
            self.m.mav.param_set_send(1, 1, name.encode(), value, L.MAV_PARAM_TYPE_REAL32)
        else:
            self.m.mav.param_request_read_send(1, 1, name.encode(), -1)
        pv = self.recv({"PARAM_VALUE"}, 5, lambda p: p.param_id == name)
        return pv.param_value

    def close(self):
        self.m.close()


@pytest.fixture
def gcs(sitl):
    g = Gcs(sitl.url)
    yield g
    g.close()


@pytest.mark.sitl(speedup=5)
def test_compass_calibration_as_qgroundcontrol_drives_it(gcs):
    gcs.param("COMPASS_OFS_X", 0.0)
    assert gcs.command(L.MAV_CMD_DO_CANCEL_MAG_CAL) == L.MAV_RESULT_ACCEPTED   # "onboard cal supported"
    assert gcs.param("COMPASS_CAL_FIT", 100.0) == 100.0                     # QGC's bump, accepted
    assert gcs.command(L.MAV_CMD_DO_START_MAG_CAL, 1, 0, 1, 0, 0) == L.MAV_RESULT_ACCEPTED
    pct = []
    while True:
        msg = gcs.recv({"MAG_CAL_PROGRESS", "MAG_CAL_REPORT"}, 20)
        assert msg is not None, pct
        if msg.get_type() == "MAG_CAL_REPORT":
            break
        assert msg.compass_id == 0 and msg.cal_mask == 1
        pct.append(msg.completion_pct)
    assert len(pct) > 5 and pct == sorted(pct) and pct[-1] > 80
    assert msg.cal_status == L.MAG_CAL_SUCCESS and msg.autosaved == 1 and msg.fitness > 0
    assert (msg.ofs_x, msg.ofs_y, msg.ofs_z) == (5.0, 13.0, -18.0)
    assert gcs.param("COMPASS_OFS_X") == 5.0


@pytest.mark.sitl(speedup=5)
def test_level_calibration_says_the_trim(gcs):
    assert gcs.command(L.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2) == L.MAV_RESULT_ACCEPTED
    assert gcs.recv({"STATUSTEXT"}, 5, lambda t: t.text.startswith("Trim OK: roll=")) is not None


@pytest.mark.sitl(speedup=2)
def test_motor_test_spins_one_motor_on_servo_output_raw(gcs):
    # motor 1 of the test order (front) is ArduCopter QUAD-PLUS output 3; 50 % = 1500 us
    assert gcs.command(L.MAV_CMD_DO_MOTOR_TEST, 1, L.MOTOR_TEST_THROTTLE_PERCENT, 50, 3, 0) == L.MAV_RESULT_ACCEPTED
    hb = gcs.recv({"HEARTBEAT"}, 5, lambda h: h.get_srcComponent() == 1 and h.base_mode & L.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None
    so = gcs.recv({"SERVO_OUTPUT_RAW"}, 5, lambda s: s.servo3_raw > 1100)
    assert so is not None and abs(so.servo3_raw - 1500) < 30
    assert (so.servo1_raw, so.servo2_raw, so.servo4_raw) == (1000, 1000, 1000)
    assert gcs.recv({"STATUSTEXT"}, 10, lambda t: t.text == "finished motor test") is not None
    so = gcs.recv({"SERVO_OUTPUT_RAW"}, 5)
    assert so.servo3_raw == 1000
    assert "starting motor test" in gcs.texts


@pytest.mark.sitl(speedup=5)
def test_gripper_release_in_flight_drops_the_canister(gcs):
    assert gcs.command(L.MAV_CMD_DO_SET_MODE, L.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4) == L.MAV_RESULT_ACCEPTED
    assert gcs.command(L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == L.MAV_RESULT_ACCEPTED
    assert gcs.command(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 6) == L.MAV_RESULT_ACCEPTED
    assert gcs.recv({"STATUSTEXT"}, 30, lambda t: t.text.startswith("Takeoff complete")) is not None
    load = gcs.recv({"GLOBAL_POSITION_INT"}, 5, lambda p: p.get_srcSystem() == 101)
    assert load.relative_alt > 4000                                   # hanging 0.3 m below the quad
    assert gcs.command(L.MAV_CMD_DO_GRIPPER, 1, 0) == L.MAV_RESULT_ACCEPTED
    assert gcs.recv({"STATUSTEXT"}, 10, lambda t: t.text == "Gripper load released") is not None
    load = gcs.recv({"GLOBAL_POSITION_INT"}, 10, lambda p: p.get_srcSystem() == 101 and p.relative_alt < 300)
    assert load is not None                                           # on the ground
    tension = gcs.recv({"NAMED_VALUE_FLOAT"}, 5, lambda n: n.name == "tension")
    assert tension.value == 0.0
    quad = gcs.recv({"GLOBAL_POSITION_INT"}, 5, lambda p: p.get_srcSystem() == 1)
    assert quad.relative_alt > 5000                                   # the quad flies on
