"""MavlinkCore without sockets: frames in from a pymavlink encoder, replies decoded."""
from __future__ import annotations

import math
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode, MODE_NUMBERS
from gcs_bridge import identity
from gcs_bridge.core import MavlinkCore
from gcs_bridge.ftp import pack_params
from gcs_bridge.outbox import SIGNING_EPOCH
from conftest import MemGcs


def types(msgs):
    return [m.get_type() for m in msgs]


# ------------------------------------------------------------------------------ heartbeat
def test_heartbeat_1hz_sim_time_and_fields(gcs):
    msgs = gcs.step(0.02, 250)  # 5 s
    hbs = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert 5 <= len(hbs) <= 6
    hb = hbs[-1]
    assert hb.type == mav.MAV_TYPE_QUADROTOR and hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == MODE_NUMBERS[Mode.STABILIZE]
    assert hb.system_status == mav.MAV_STATE_STANDBY
    assert hb.get_srcSystem() == 1


def test_heartbeat_follows_sim_time_not_wall(gcs, vehicle):
    # wall advances 5 s while sim stands still: one heartbeat only
    msgs = gcs.step(0.05, 100, advance_sim=False)
    assert len([m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]) == 1
    # sim runs 10 s while wall runs 1 s: ~10 heartbeats
    got = []
    for _ in range(50):
        vehicle.advance(0.2)
        got += gcs.step(0.02, advance_sim=False)
    assert 9 <= len([m for m in got if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]) <= 11


def test_canister_component(gcs, vehicle):
    vehicle.pos = [0.0, 0.0, 5.0]  # the fake's canister hangs 2 m below
    msgs = gcs.step(0.02, 150)
    load_sys = 1 + identity.LOAD_SYSID_OFFSET
    load = [m for m in msgs if (m.get_srcSystem(), m.get_srcComponent()) == (load_sys, identity.LOAD_COMPID)]
    hb = [m for m in load if m.get_type() == "HEARTBEAT"]
    # its own system (like ArduPilot's slung payload): not an autopilot, so no GCS takes it for a vehicle
    assert hb and hb[0].autopilot == mav.MAV_AUTOPILOT_INVALID and hb[0].type == mav.MAV_TYPE_GENERIC
    gpi = [m for m in load if m.get_type() == "GLOBAL_POSITION_INT"]
    assert 12 <= len(gpi) <= 18                      # 5 Hz over 3 s, so it shows on a map
    assert gpi[-1].relative_alt == 3000              # the canister 2 m below the vehicle at 5 m
    # the vehicle's own position is not overwritten: its GLOBAL_POSITION_INT comes from system 1
    veh = [m for m in msgs if m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == 1]
    assert veh and veh[-1].relative_alt == 5000
    # tension, swing, submerged fraction and fill as NAMED_VALUE_FLOATs of the vehicle
    nvm = [m for m in msgs if m.get_type() == "NAMED_VALUE_FLOAT" and m.get_srcSystem() == 1]
    nv = {m.name: m.value for m in nvm}
    assert set(nv) == {"tension", "swing", "submerged", "fill_ml", "load_dn", "load_de", "load_dd"}
    assert 5 <= len(nvm) / 7 <= 7  # 2 Hz over 3 s
    assert nv["tension"] == 1.0 and nv["load_dd"] == pytest.approx(2.0)
    # its position rate can be changed by a command addressed to the canister's system
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, -1,
                      target_component=identity.LOAD_COMPID, target_system=load_sys)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.get_srcSystem() == load_sys
    later = gcs.step(0.02, 100)
    assert not [m for m in later if m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == load_sys]


def test_default_streams_without_request(gcs):
    msgs = gcs.step(0.02, 150)  # 3 s
    t = types(msgs)
    for name in ("SYS_STATUS", "GPS_RAW_INT", "GLOBAL_POSITION_INT", "ATTITUDE", "ATTITUDE_QUATERNION",
                 "VFR_HUD", "HOME_POSITION", "EXTENDED_SYS_STATE", "BATTERY_STATUS", "SYSTEM_TIME",
                 "LOCAL_POSITION_NED", "SERVO_OUTPUT_RAW", "DISTANCE_SENSOR", "MISSION_CURRENT", "RAW_IMU"):
        assert name in t, name
    assert 25 <= t.count("ATTITUDE") <= 32  # 10 Hz over 3 s
    ss = [m for m in msgs if m.get_type() == "SYS_STATUS"][-1]
    need = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
            | mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_PREARM_CHECK | mav.MAV_SYS_STATUS_SENSOR_BATTERY)
    assert ss.onboard_control_sensors_present & need == need
    assert ss.onboard_control_sensors_health & need == need
    assert ss.voltage_battery > 12000


def test_global_position_matches_origin(gcs, vehicle):
    vehicle.pos = [10.0, 20.0, 5.0]
    m = gcs.wait_type("GLOBAL_POSITION_INT")
    lat, lon, alt = vehicle.origin.to_geodetic(10.0, 20.0, 5.0)
    assert m.lat == round(lat * 1e7) and m.lon == round(lon * 1e7)
    assert m.relative_alt == 5000 and abs(m.alt - round(alt * 1000)) <= 1
    lp = gcs.wait_type("LOCAL_POSITION_NED")
    assert (lp.x, lp.y, lp.z) == pytest.approx((20.0, 10.0, -5.0))


def test_servo_output_order(gcs, vehicle):
    vehicle.armed = True
    orig = vehicle.telemetry

    def tel():
        import dataclasses
        t = orig()
        return dataclasses.replace(t, motor_voltages=(1.0, 2.0, 3.0, 4.0), motor_max_voltage=4.0)
    vehicle.telemetry = tel
    m = gcs.wait_type("SERVO_OUTPUT_RAW")
    assert (m.servo1_raw, m.servo2_raw, m.servo3_raw, m.servo4_raw) == (1500, 2000, 1250, 1750)


def test_request_data_stream_and_message_interval(gcs):
    gcs.send(gcs.mav.request_data_stream_encode(1, 1, mav.MAV_DATA_STREAM_ALL, 4, 1))
    msgs = gcs.step(0.02, 100)  # 2 s
    assert 6 <= types(msgs).count("ATTITUDE") <= 10
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 20000)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    msgs = gcs.step(0.01, 100)  # 1 s at 50 Hz requested, poll-limited to 100 Hz
    assert 40 <= types(msgs).count("ATTITUDE") <= 52
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, -1)
    msgs = gcs.step(0.02, 50)
    assert "ATTITUDE" not in types(msgs)
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    gcs.send(gcs.mav.request_data_stream_encode(1, 1, mav.MAV_DATA_STREAM_EXTRA1, 0, 0))
    ack = gcs.command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD)
    assert ack.result == mav.MAV_RESULT_ACCEPTED


def test_request_message_autopilot_version(gcs):
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    av = gcs.wait_type("AUTOPILOT_VERSION")
    for bit in (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT, mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT,
                mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
                mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT, mav.MAV_PROTOCOL_CAPABILITY_FTP):
        assert av.capabilities & bit
    assert not av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert not av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    assert av.flight_sw_version >> 24 == 4
    ack = gcs.command(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and gcs.wait_type("AUTOPILOT_VERSION")
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, 435)  # AVAILABLE_MODES: not in our dialect
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and gcs.wait_type("HOME_POSITION", timeout=0.1)


# ------------------------------------------------------------------------------- commands
def test_every_command_is_acked_unknown_unsupported(gcs):
    ack = gcs.command(31337)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    gcs.send(gcs.mav.command_int_encode(1, 1, 0, 31337, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert gcs.wait_type("COMMAND_ACK", command=31337).result == mav.MAV_RESULT_UNSUPPORTED
    # commands for another system are not ours to answer
    gcs.send(gcs.mav.command_long_encode(7, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0))
    assert gcs.wait_type("COMMAND_ACK", timeout=0.3) is None
    # the canister answers for itself
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_component=identity.LOAD_COMPID,
                      target_system=1 + identity.LOAD_SYSID_OFFSET)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ack.get_srcComponent() == identity.LOAD_COMPID


def test_guided_arm_takeoff_land(gcs, vehicle):
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED  # STABILIZE is armable in the fake
    gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    ack = gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert any(m.get_type() == "STATUSTEXT" and "GUIDED" in m.text for m in gcs.received)
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.custom_mode == 4)
    assert hb is not None
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                  and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.calls[-1] == ("takeoff", 5.0)
    m = gcs.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcComponent() == 1
                 and m.relative_alt > 4900, timeout=10)
    assert m is not None
    ess = gcs.wait_type("EXTENDED_SYS_STATE")
    assert ess.landed_state == mav.MAV_LANDED_STATE_IN_AIR
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == mav.MAV_RESULT_ACCEPTED
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.custom_mode == 9)
    assert hb is not None
    hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                  and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, timeout=15)
    assert hb is not None


def test_force_arm_and_set_mode_message(gcs, vehicle):
    vehicle.armable = False
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.calls[-1] == ("arm", True)
    gcs.send(gcs.mav.set_mode_encode(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6))
    ack = gcs.wait_type("COMMAND_ACK", command=mav.MAVLINK_MSG_ID_SET_MODE)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and vehicle.mode == Mode.RTL
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 1)  # ACRO
    assert ack.result == mav.MAV_RESULT_DENIED
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 0, 4)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED


def test_retry_with_confirmation_is_not_executed_twice(gcs, vehicle):
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    n = len(vehicle.calls)
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4, confirmation=1)
    assert len(vehicle.calls) == n


def test_other_commands(gcs, vehicle):
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 0, 5.0, -1).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.speed == 5.0
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 0, 500.0).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 0, float("nan")).result == mav.MAV_RESULT_DENIED
    vehicle.pos = [3.0, 4.0, 0.0]
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 1).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.home == (3.0, 4.0, 0.0)
    lat, lon, _ = vehicle.origin.to_geodetic(50.0, -20.0, 0.0)
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, vehicle.origin.alt0 + 2).result == 0
    assert vehicle.home == pytest.approx((50.0, -20.0, 2.0), abs=0.5)  # float32 degrees
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 95.0, lon, 0).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_MISSION_START).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 3).result == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.mode == Mode.RTL


def test_reposition_command_int(gcs, vehicle):
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon, _ = vehicle.origin.to_geodetic(30.0, 40.0, 0.0)
    gcs.send(gcs.mav.command_int_encode(1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION,
                                        0, 0, -1, 0, 0, 90.0, round(lat * 1e7), round(lon * 1e7), 12.0))
    ack = gcs.wait_type("COMMAND_ACK", command=mav.MAV_CMD_DO_REPOSITION)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    call = vehicle.calls[-1]
    assert call[0] == "reposition"
    assert call[1] == pytest.approx((30.0, 40.0, 12.0), abs=0.02)
    assert call[2] == pytest.approx(0.0, abs=1e-9)  # yaw 90 deg (east) = psi 0


def test_position_targets(gcs, vehicle):
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    only_pos = 0b0000_1111_1111_1000
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, only_pos,
                                                          10.0, 5.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step()
    t = vehicle.calls[-1][1]
    assert t.pos_enu == (5.0, 10.0, 3.0) and t.vel_enu is None and t.yaw is None and t.yaw_rate is None
    only_vel_yaw = 0b0000_1001_1100_0111
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, only_vel_yaw,
                                                          0, 0, 0, 1.0, 2.0, -0.5, 0, 0, 0, 0.0, 0))
    gcs.step()
    t = vehicle.calls[-1][1]
    assert t.pos_enu is None and t.vel_enu == (2.0, 1.0, 0.5)
    assert t.yaw == pytest.approx(math.pi / 2) and t.yaw_rate is None
    lat, lon, _ = vehicle.origin.to_geodetic(-7.0, 8.0, 0.0)
    gcs.send(gcs.mav.set_position_target_global_int_encode(
        0, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_pos, round(lat * 1e7), round(lon * 1e7), 4.0,
        0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step()
    t = vehicle.calls[-1][1]
    assert t.pos_enu == pytest.approx((-7.0, 8.0, 4.0), abs=0.02)
    n = len(vehicle.calls)
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, only_pos,
                                                          float("nan"), 5.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.send(gcs.mav.set_position_target_global_int_encode(
        0, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_pos, 950000000, 0, 4.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step()
    assert len(vehicle.calls) == n  # NaN / out-of-range targets dropped


# ------------------------------------------------------------------------------ parameters
def _fetch_all(gcs, timeout=10.0):
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    got = {}
    count = None
    t = 0.0
    while t < timeout:
        for m in gcs.step(0.02):
            if m.get_type() == "PARAM_VALUE":
                got[m.param_index] = m
                count = m.param_count
        t += 0.02
        if count is not None and len(got) == count:
            break
    return got, count


def test_param_list_streamed_not_burst(gcs, vehicle):
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    first = [m for m in gcs.step(0.02) if m.get_type() == "PARAM_VALUE"]
    assert 0 < len(first) < len(vehicle.params)
    got, count = _fetch_all(gcs)
    assert count == len(vehicle.params) and len(got) == count
    m = got[vehicle.params.index("SYSID_THISMAV")]
    assert m.param_id == "SYSID_THISMAV" and m.param_type == mav.MAV_PARAM_TYPE_INT32 and m.param_value == 1.0
    m = got[vehicle.params.index("RTL_ALT")]
    assert m.param_type == mav.MAV_PARAM_TYPE_REAL32


def test_param_read_and_set(gcs, vehicle):
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"RTL_ALT", -1))
    m = gcs.wait_type("PARAM_VALUE")
    assert m.param_id == "RTL_ALT" and m.param_value == 1000 and m.param_index == vehicle.params.index("RTL_ALT")
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"", 3))
    assert gcs.wait_type("PARAM_VALUE").param_index == 3
    gcs.send(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", 1500, mav.MAV_PARAM_TYPE_REAL32))
    m = gcs.wait_type("PARAM_VALUE")
    assert m.param_value == 1500 and vehicle.params["RTL_ALT"] == 1500
    # out of range: refused, answered with the value in force, and a reason
    gcs.send(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", 1e9, mav.MAV_PARAM_TYPE_REAL32))
    m = gcs.wait_type("PARAM_VALUE")
    assert m.param_value == 1500
    assert any(x.get_type() == "STATUSTEXT" and "RTL_ALT" in x.text for x in gcs.received)
    gcs.send(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", float("nan"), mav.MAV_PARAM_TYPE_REAL32))
    assert gcs.wait_type("PARAM_VALUE").param_value == 1500
    gcs.send(gcs.mav.param_set_encode(1, 1, b"NO_SUCH_PARAM", 1, mav.MAV_PARAM_TYPE_REAL32))
    assert gcs.wait_type("PARAM_VALUE", timeout=0.3) is None
    # persisted
    assert '"RTL_ALT": 1500' in vehicle.params.path.read_text()


# ------------------------------------------------------------------------------------ FTP
def _ftp(gcs, seq, opcode, size=0, offset=0, payload=b"", session=0):
    hdr = struct.pack("<HBBBBBBI", seq, session, opcode, size, 0, 0, 0, offset)
    data = (hdr + payload).ljust(251, b"\x00")
    gcs.send(gcs.mav.file_transfer_protocol_encode(0, 1, 1, list(data)))


def _ftp_replies(msgs):
    out = []
    for m in msgs:
        if m.get_type() == "FILE_TRANSFER_PROTOCOL":
            raw = bytes(m.payload)
            seq, ses, op, size, req, bc, _, ofs = struct.unpack("<HBBBBBBI", raw[:12])
            out.append((op, req, size, bc, ofs, raw[12:12 + size]))
    return out


def test_ftp_param_pck_roundtrip(gcs, vehicle):
    from MAVProxy.modules.lib.param_ftp import ftp_param_decode
    _ftp(gcs, 1, 4, len(b"@PARAM/param.pck?withdefaults=1"), 0, b"@PARAM/param.pck?withdefaults=1")
    r = _ftp_replies(gcs.step())
    assert r[0][0] == 128 and r[0][1] == 4
    size = struct.unpack("<I", r[0][5][:4])[0]
    _ftp(gcs, 2, 15, 239, 0)
    r = _ftp_replies(gcs.step())
    data = b"".join(x[5] for x in r if x[0] == 128)
    assert len(data) == size and r[-1][3] == 1
    pdata = ftp_param_decode(data)
    assert pdata is not None and len(pdata.params) == len(vehicle.params)
    values = {n.decode(): v for n, v, _ in pdata.params}
    assert values["RTL_ALT"] == 1000 and values["SYSID_THISMAV"] == 1
    assert data == pack_params(vehicle.params)
    _ftp(gcs, 3, 15, 239, size)
    r = _ftp_replies(gcs.step())
    assert r[0][0] == 129 and r[0][5][0] == 6  # EOF
    _ftp(gcs, 4, 4, 8, 0, b"/nothing")
    r = _ftp_replies(gcs.step())
    assert r[0][0] == 129 and r[0][5][0] == 10  # file not found
    _ftp(gcs, 5, 3, 1, 0, b"/")
    assert _ftp_replies(gcs.step())[0][0] == 129


# ------------------------------------------------------------------------------------ signing
def test_signing_rejects_unsigned_accepts_signed(vehicle):
    key = bytes(range(32))
    core = MavlinkCore(vehicle, sysid=1, origin=vehicle.origin, signing_key=key)
    gcs = MemGcs(core, vehicle)
    gcs.wall = 1.7e9  # signing timestamps count from 2015
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    assert ack is None and vehicle.mode == Mode.STABILIZE
    assert core.stats["rx_rejected_signature"] >= 1
    gcs.mav.signing.secret_key = key
    gcs.mav.signing.sign_outgoing = True
    gcs.mav.signing.timestamp = int((gcs.wall - SIGNING_EPOCH) * 1e5)
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    assert ack._signed is False  # our parser has no key; the frame itself carries a signature
    assert ack.get_msgbuf()[2] & mav.MAVLINK_IFLAG_SIGNED


# ---------------------------------------------------------------------------------- GCS link
def test_gcs_heartbeat_loss_counts_wall_time(gcs, vehicle):
    gcs.step(0.1, 10)
    assert vehicle.gcs_lost == 0  # never saw a GCS: no failsafe
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert vehicle.gcs_beats == [255]
    st = gcs.wait_type("STATUSTEXT", timeout=0.2)
    assert st is not None and "ArduCopter" in st.text
    # sim time racing ahead (speed-up) does not trip it ...
    for _ in range(10):
        vehicle.advance(10.0)
        gcs.step(0.1, advance_sim=False)
    assert vehicle.gcs_lost == 0
    # ... but FS_GCS_TIMEOUT (5 s) of wall time without a heartbeat does, once
    gcs.step(0.5, 10, advance_sim=False)
    assert vehicle.gcs_lost == 1
    gcs.step(0.5, 10, advance_sim=False)
    assert vehicle.gcs_lost == 1
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert not gcs.core.gcs_link_lost


def test_non_gcs_heartbeat_not_counted(gcs, vehicle):
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert vehicle.gcs_beats == []


# --------------------------------------------------------------------------- robustness
def test_mavlink1_input_accepted(gcs, vehicle):
    gcs.send(gcs.mav.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0), mavlink1=True)
    assert gcs.wait_type("COMMAND_ACK") is not None and vehicle.mode == Mode.GUIDED


def test_garbage_and_bad_crc_do_not_raise(gcs, vehicle):
    buf = bytearray()
    m = gcs.mav.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
    frame = bytearray(m.pack(gcs.mav))
    frame[-1] ^= 0xFF  # bad CRC
    gcs.send_raw(bytes(frame))
    gcs.send_raw(b"\xfd\x09")  # truncated
    gcs.send_raw(bytes(range(256)) * 4)
    assert vehicle.mode == Mode.STABILIZE
    assert gcs.core.stats["rx_bad"] >= 1
    # the link still works afterwards
    gcs.send(m)
    assert gcs.wait_type("COMMAND_ACK", command=mav.MAV_CMD_DO_SET_MODE) is not None
    del buf


def test_vehicle_exceptions_are_contained(gcs, vehicle):
    def boom(*a, **k):
        raise RuntimeError("boom")
    vehicle.arm = boom
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mav.MAV_RESULT_FAILED
    vehicle.telemetry = boom
    gcs.step(0.1, 20)  # no exception
    assert gcs.core.stats["handler_errors"] > 0


def test_timesync_answered(gcs, vehicle):
    vehicle.advance(2.0)
    gcs.send(gcs.mav.timesync_encode(0, 123456))
    ts = gcs.wait_type("TIMESYNC")
    assert ts.ts1 == 123456 and ts.tc1 == pytest.approx(2.0e9, rel=0.05)
