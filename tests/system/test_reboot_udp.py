"""PREFLIGHT_REBOOT_SHUTDOWN over real UDP with pymavlink against `slung-sitl run` (its composition root
rebuilds the vehicle from the state dir): ACCEPTED, the link goes silent (longer than QGroundControl's
3.5 s link timeout), the vehicle comes back, and an "at restart" parameter set before it is in force
(SYSID_THISMAV: the heartbeats come from the new system id). PREFLIGHT_STORAGE's reset takes effect the
same way."""
from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

L = mavutil.mavlink


def _connect(url):
    m = mavutil.mavlink_connection(url, source_system=255, source_component=190)
    assert m.wait_heartbeat(timeout=20) is not None
    return m


def _beat(m):
    m.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def _command(m, sysid, cmd, *p, timeout=10.0):
    p = list(p) + [0.0] * (7 - len(p))
    m.mav.command_long_send(sysid, 1, cmd, 0, *p)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        a = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if a is not None and a.command == cmd:
            return a
    return None


def _param(m, sysid, name, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m.mav.param_request_read_send(sysid, 1, name.encode(), -1)
        pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
        while pv is not None and pv.param_id != name:
            pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if pv is not None and pv.get_srcSystem() == sysid:
            return pv.param_value
    return None


def _gap(m, timeout=40.0):
    """Through the restart's silence: (wall time of the last vehicle heartbeat before it, of the first
    after it, that heartbeat)."""
    last = time.monotonic()
    end = last + timeout
    while time.monotonic() < end:
        _beat(m)
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is None or hb.get_srcComponent() != 1 or hb.autopilot != L.MAV_AUTOPILOT_ARDUPILOTMEGA:
            continue
        now = time.monotonic()
        if now - last > 3.0:
            return last, now, hb
        last = now
    raise AssertionError("the link never went silent and came back")


@pytest.mark.sitl(speedup=2)
def test_reboot_drops_the_link_and_comes_back_with_the_at_restart_parameter_in_force(sitl):
    m = _connect(sitl.url)
    m.mav.param_set_send(1, 1, b"SYSID_THISMAV", 7, L.MAV_PARAM_TYPE_INT32)
    pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
    assert pv is not None and pv.param_value == 7
    assert _param(m, 1, "SYSID_THISMAV") == 7             # stored; still system 1 until the restart
    ack = _command(m, 1, L.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
    assert ack is not None and ack.result == L.MAV_RESULT_ACCEPTED
    last, back, hb = _gap(m)
    assert back - last > 3.5                                # the link was silent (QGC: link lost)
    assert hb.get_srcSystem() == 7                          # and came back as system 7
    assert _param(m, 7, "SYSID_THISMAV") == 7
    # it booted again: a fresh clock
    st = m.recv_match(type="SYSTEM_TIME", blocking=True, timeout=5)
    assert st is not None and st.time_boot_ms < 60_000
    m.close()


@pytest.mark.sitl(speedup=2)
def test_parameter_reset_then_reboot_comes_back_on_the_defaults(sitl):
    m = _connect(sitl.url)
    m.mav.param_set_send(1, 1, b"WPNAV_SPEED", 750, L.MAV_PARAM_TYPE_REAL32)
    assert m.recv_match(type="PARAM_VALUE", blocking=True, timeout=5).param_value == 750
    ack = _command(m, 1, L.MAV_CMD_PREFLIGHT_STORAGE, 2)
    assert ack is not None and ack.result == L.MAV_RESULT_ACCEPTED
    assert _param(m, 1, "WPNAV_SPEED") == 750               # in force until the restart
    ack = _command(m, 1, L.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
    assert ack is not None and ack.result == L.MAV_RESULT_ACCEPTED
    last, back, hb = _gap(m)
    assert back - last > 3.5 and hb.get_srcSystem() == 1
    assert _param(m, 1, "WPNAV_SPEED") == 300
    m.close()

