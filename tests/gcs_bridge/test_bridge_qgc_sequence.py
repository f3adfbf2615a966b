"""QGroundControl's InitialConnectStateMachine, replayed with pymavlink over real UDP, then the
ArduCopter-plugin takeoff (GUIDED -> arm -> NAV_TAKEOFF)."""
from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from autopilot.sitl import build_vehicle
from conftest import free_udp_port

L = mavutil.mavlink


def _wait(m, type_, timeout=10.0, cond=None, beat=None):
    t0 = time.monotonic()
    last = 0.0
    while time.monotonic() - t0 < timeout:
        if beat is not None and time.monotonic() - last > 1.0:
            beat()
            last = time.monotonic()
        msg = m.recv_match(type=type_, blocking=True, timeout=0.1)
        if msg is not None and (cond is None or cond(msg)):
            return msg
    return None


@pytest.mark.parametrize("which", ["fake", "real"])
def test_qgc_connect_sequence_then_takeoff(live, which, tmp_path):
    port = free_udp_port()
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        vehicle = None
        if which == "real":
            vehicle = build_vehicle(state_dir=tmp_path / "real")
        r = live(outs=[("127.0.0.1", port)], speedup=1.0, vehicle=vehicle)

        def beat():
            m.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, L.MAV_STATE_ACTIVE)

        hb = _wait(m, "HEARTBEAT", cond=lambda h: h.get_srcComponent() == 1, beat=beat)
        assert hb.autopilot == L.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.type == L.MAV_TYPE_QUADROTOR

        def cmd(c, *p, cond=None):
            p = list(p) + [0] * (7 - len(p))
            m.mav.command_long_send(1, 1, c, 0, *p)
            return _wait(m, "COMMAND_ACK", cond=lambda a: a.command == c, beat=beat)

        # 1. AUTOPILOT_VERSION
        assert cmd(L.MAV_CMD_REQUEST_MESSAGE, L.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == L.MAV_RESULT_ACCEPTED
        av = _wait(m, "AUTOPILOT_VERSION", beat=beat)
        assert av.capabilities & L.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        # 2. AVAILABLE_MODES (435): honest "unsupported"; QGC then uses the plugin's mode table
        assert cmd(L.MAV_CMD_REQUEST_MESSAGE, 435).result == L.MAV_RESULT_UNSUPPORTED
        # 3. parameters, complete, missing ones re-read by index
        m.mav.param_request_list_send(1, 1)
        got, count = set(), None
        t0 = time.monotonic()
        while time.monotonic() - t0 < 15 and (count is None or len(got) < count):
            pv = _wait(m, "PARAM_VALUE", timeout=1.0, beat=beat)
            if pv is None and count is not None:
                for i in sorted(set(range(count)) - got)[:10]:
                    m.mav.param_request_read_send(1, 1, b"", i)
                continue
            if pv is not None:
                count = pv.param_count
                got.add(pv.param_index)
        assert count == len(r.vehicle.params) and len(got) == count
        # 4. mission, fence, rally
        for mtype in (L.MAV_MISSION_TYPE_MISSION, L.MAV_MISSION_TYPE_FENCE, L.MAV_MISSION_TYPE_RALLY):
            m.mav.mission_request_list_send(1, 1, mtype)
            mc = _wait(m, "MISSION_COUNT", cond=lambda c: c.mission_type == mtype, beat=beat)
            # no mission: ArduPilot's item 0, home, alone (QGC reads it as the home position)
            assert mc is not None and mc.count == (1 if mtype == L.MAV_MISSION_TYPE_MISSION else 0)
            if mc.count:
                m.mav.mission_request_int_send(1, 1, 0, mtype)
                it = _wait(m, "MISSION_ITEM_INT", beat=beat)
                assert it is not None and (it.seq, it.command, it.frame) == (0, 16, L.MAV_FRAME_GLOBAL)
            m.mav.mission_ack_send(1, 1, L.MAV_MISSION_ACCEPTED, mtype)
        # 5. streams
        m.mav.request_data_stream_send(1, 1, L.MAV_DATA_STREAM_ALL, 4, 1)
        for msg_id in (L.MAVLINK_MSG_ID_HOME_POSITION, L.MAVLINK_MSG_ID_EXTENDED_SYS_STATE):
            assert cmd(L.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1000000).result == L.MAV_RESULT_ACCEPTED
        assert _wait(m, "HOME_POSITION", beat=beat) is not None
        # "Ready to fly" once the estimator has converged (0.5 s of sim time after boot: on a quiet
        # machine the sequence above can be done before that, and QGC waits for the bit as well)
        ss = _wait(m, "SYS_STATUS", beat=beat,
                   cond=lambda s: s.onboard_control_sensors_health & L.MAV_SYS_STATUS_PREARM_CHECK)
        assert ss is not None
        # takeoff as the ArduCopter plugin does it
        assert cmd(L.MAV_CMD_DO_SET_MODE, L.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4).result == 0
        assert _wait(m, "HEARTBEAT", cond=lambda h: h.get_srcComponent() == 1 and h.custom_mode == 4, beat=beat)
        assert cmd(L.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert cmd(L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.5).result == 0
        hb = _wait(m, "HEARTBEAT", beat=beat, cond=lambda h: h.get_srcComponent() == 1
                   and h.system_status == L.MAV_STATE_ACTIVE and h.base_mode & L.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb is not None  # QGC: "flying"
        assert _wait(m, "GLOBAL_POSITION_INT", timeout=15, beat=beat,
                     cond=lambda g: g.get_srcComponent() == 1 and g.relative_alt > 2400) is not None
        if which == "fake":
            assert r.vehicle.gcs_beats and r.vehicle.gcs_lost == 0
        else:
            assert "gcs" not in r.vehicle.failsafes and r.vehicle.armed
    finally:
        m.close()
