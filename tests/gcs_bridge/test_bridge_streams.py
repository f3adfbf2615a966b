"""The telemetry streams: heartbeat, stream rates in sim time, the wall-clock cap, the canister's own
system, message-interval requests, AUTOPILOT_VERSION, events, TIMESYNC; through the router, then the
service alone with both clocks fired by hand."""
from __future__ import annotations

import dataclasses

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode, number_of
from conftest import as_received, drained
from gcs_bridge import identity
from gcs_bridge.commands import Command
from gcs_bridge.streams import TelemetryStreams
from mission.status import Event


def types(msgs):
    return [m.get_type() for m in msgs]


def test_heartbeat_1hz_sim_time_and_fields(gcs):
    msgs = gcs.step(0.02, 250)  # 5 s
    hbs = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert 5 <= len(hbs) <= 6
    hb = hbs[-1]
    assert hb.type == mav.MAV_TYPE_QUADROTOR and hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == number_of(Mode.STABILIZE)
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
                mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT, mav.MAV_PROTOCOL_CAPABILITY_FTP,
                # (QGC's GeoFenceManager / RallyPointManager::supported() read these two)
                mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE, mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY):
        assert av.capabilities & bit
    assert av.flight_sw_version >> 24 == 4
    # ArduPilot's git hash: 8 ASCII hex characters (QGC shows them as the firmware's git hash)
    custom = bytes(av.flight_custom_version).decode("ascii")
    assert len(custom) == 8 and int(custom, 16) >= 0 and custom == identity.FIRMWARE_HASH
    assert custom in identity.VERSION_TEXT and identity.VERSION_TEXT.startswith("ArduCopter V4.5.7 (")
    ack = gcs.command(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and gcs.wait_type("AUTOPILOT_VERSION")
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, 435)  # AVAILABLE_MODES: not in our dialect
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and gcs.wait_type("HOME_POSITION", timeout=0.1)


def test_timesync_answered(gcs, vehicle):
    vehicle.advance(2.0)
    gcs.send(gcs.mav.timesync_encode(0, 123456))
    ts = gcs.wait_type("TIMESYNC")
    assert ts.ts1 == 123456 and ts.tc1 == pytest.approx(2.0e9, rel=0.05)


# ------------------------------------------------------------------------------ the service alone
@pytest.fixture
def streams(vehicle, outbox, snapshot):
    return TelemetryStreams(vehicle, outbox, snapshot, vehicle.origin, sysid=1)


def _run(streams, snapshot, outbox, polls, dt_wall, dt_sim, wall=1000.0, sim=0.0):
    """``polls`` polls, the clocks advanced by hand; every message sent, in order."""
    got = []
    for _ in range(polls):
        wall += dt_wall
        sim += dt_sim
        snapshot.invalidate()
        streams.poll(wall, sim)
        got += [m for _, m in drained(outbox)]
    return got


def _cmd(gcs_enc, command, *params, wall=0.0, sim=0.0):
    p = list(params) + [0.0] * (7 - len(params))
    return Command.from_msg(as_received(gcs_enc.command_long_encode(1, 1, command, 0, *p)), "gcs", wall, sim)


def test_wall_clock_cap_per_stream_at_high_speedup(streams, snapshot, outbox):
    # 1000x: a sim second per wall millisecond. ATTITUDE (10 Hz sim) would be 10000/s of wall time;
    # it is capped at max_stream_wall_hz (50/s, with 10 % slack) and at one per poll
    got = _run(streams, snapshot, outbox, polls=1000, dt_wall=0.001, dt_sim=1.0)
    n = types(got).count("ATTITUDE")
    assert 50 <= n <= 56, n
    assert types(got).count("HEARTBEAT") >= 999             # the heartbeat is not capped: 1 Hz of sim


def test_cap_never_cuts_below_the_requested_rate(streams, snapshot, outbox, gcs_enc):
    handler = streams.command_handlers()[mav.MAV_CMD_SET_MESSAGE_INTERVAL]
    assert handler(_cmd(gcs_enc, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 5000)).ok
    got = _run(streams, snapshot, outbox, polls=1000, dt_wall=0.001, dt_sim=0.001)   # real time, 1 s
    n = types(got).count("ATTITUDE")
    assert 190 <= n <= 201, n                                 # 200 Hz asked, 200 Hz given


def test_get_message_interval_reports_what_is_in_force(streams, outbox, gcs_enc):
    handlers = streams.command_handlers()

    def interval(mid):
        cmd = _cmd(gcs_enc, mav.MAV_CMD_GET_MESSAGE_INTERVAL, mid)
        assert handlers[mav.MAV_CMD_GET_MESSAGE_INTERVAL](cmd).ok
        for fn in cmd.after:
            fn()
        (_, mi), = drained(outbox)
        assert mi.get_type() == "MESSAGE_INTERVAL" and mi.message_id == mid
        return mi.interval_us
    assert interval(mav.MAVLINK_MSG_ID_ATTITUDE) == 100000        # 10 Hz by default
    assert interval(mav.MAVLINK_MSG_ID_RAW_IMU) == 500000
    handlers[mav.MAV_CMD_SET_MESSAGE_INTERVAL](_cmd(gcs_enc, mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                                                    mav.MAVLINK_MSG_ID_ATTITUDE, -1))
    assert interval(mav.MAVLINK_MSG_ID_ATTITUDE) == -1
    handlers[mav.MAV_CMD_SET_MESSAGE_INTERVAL](_cmd(gcs_enc, mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                                                    mav.MAVLINK_MSG_ID_ATTITUDE, 0))   # 0 = default
    assert interval(mav.MAVLINK_MSG_ID_ATTITUDE) == 100000
    assert not handlers[mav.MAV_CMD_GET_MESSAGE_INTERVAL](_cmd(gcs_enc, mav.MAV_CMD_GET_MESSAGE_INTERVAL, 9999)).ok


def test_request_data_stream_groups(streams, snapshot, outbox, gcs_enc):
    streams.on_request_data_stream(as_received(gcs_enc.request_data_stream_encode(
        1, 1, mav.MAV_DATA_STREAM_ALL, 0, 0)), "gcs", 1000.0, 0.0)            # everything off
    streams.on_request_data_stream(as_received(gcs_enc.request_data_stream_encode(
        1, 1, mav.MAV_DATA_STREAM_POSITION, 2, 1)), "gcs", 1000.0, 0.0)       # position at 2 Hz
    got = types(_run(streams, snapshot, outbox, polls=100, dt_wall=0.02, dt_sim=0.02))   # 2 s
    # as ArduCopter: HOME_POSITION, EXTENDED_SYS_STATE and ATTITUDE_QUATERNION are in no stream group,
    # so MAV_DATA_STREAM_ALL leaves them at their rate (SET_MESSAGE_INTERVAL changes them)
    assert set(got) - {"HEARTBEAT", "NAMED_VALUE_FLOAT", "GLOBAL_POSITION_INT"} == {
        "LOCAL_POSITION_NED", "HOME_POSITION", "EXTENDED_SYS_STATE", "ATTITUDE_QUATERNION"}
    assert 4 <= got.count("LOCAL_POSITION_NED") <= 5


def test_events_become_messages_and_mode_changes_beat_at_once(streams, snapshot, outbox, vehicle):
    _run(streams, snapshot, outbox, polls=1, dt_wall=0.01, dt_sim=0.01)      # the first heartbeat
    vehicle.events += [Event("statustext", "hello", 9), Event("item_reached", seq=3), Event("mode", "GUIDED", 6)]
    got = _run(streams, snapshot, outbox, polls=1, dt_wall=0.01, dt_sim=0.01, sim=0.01)
    st = [m for m in got if m.get_type() == "STATUSTEXT"]
    assert [(m.text, m.severity) for m in st] == [("hello", 7), ("GUIDED", 6)]      # severity clamped
    assert [m.seq for m in got if m.get_type() == "MISSION_ITEM_REACHED"] == [3]
    hb = [m for m in got if m.get_type() == "HEARTBEAT"]
    assert [m.get_srcSystem() for m in hb] == [1, identity.load_sysid_for(1)]       # not due: sent for the mode


def test_sim_clock_restart_reschedules(core, vehicle):
    def beats(wall, sim):
        return [m for _, f in core.poll(wall, sim) for m in mav.MAVLink(None).parse_buffer(f) or []
                if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1]
    assert beats(1000.0, 100.0)
    assert not beats(1000.1, 100.5)
    assert beats(1000.2, 0.0)                  # a restarted sim clock: the heartbeat is due at once
    assert not beats(1000.3, 0.5) and beats(1000.4, 1.0)
