"""The adapter and runner over real loopback sockets, against a pymavlink client."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from conftest import free_tcp_port, free_udp_port
from gcs_bridge.adapter import instance_ports, parse_out
from gcs_bridge.runner import parse_speedup

VENV_BIN = os.path.dirname(sys.executable)


def _conn(url):
    m = mavutil.mavlink_connection(url, source_system=255, source_component=190, dialect="ardupilotmega")
    return m


def _wait(m, type_, timeout=10.0, cond=None):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        msg = m.recv_match(type=type_, blocking=True, timeout=0.2)
        if msg is not None and (cond is None or cond(msg)):
            return msg
    return None


def _gcs_beat(m):
    m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def test_parse_helpers():
    assert parse_out("udp:127.0.0.1:14550") == ("127.0.0.1", 14550)
    assert parse_out("10.0.0.2:1234") == ("10.0.0.2", 1234)
    with pytest.raises(ValueError):
        parse_out("udp:nohost")
    assert instance_ports([("127.0.0.1", 14550), ("127.0.0.1", 14540)], 5760, 2) == (
        [("127.0.0.1", 14570), ("127.0.0.1", 14560)], 5780)
    assert parse_speedup("max") == float("inf") and parse_speedup("2.5") == 2.5
    with pytest.raises(ValueError):
        parse_speedup("-1")


def test_udp_guided_arm_takeoff_and_tlog(live, tmp_path):
    port = free_udp_port()
    m = _conn(f"udpin:127.0.0.1:{port}")
    try:
        r = live(outs=[("127.0.0.1", port)], tlog=True)
        hb = m.wait_heartbeat(timeout=10)
        assert hb is not None and m.target_system == 1
        _gcs_beat(m)
        m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
        ack = _wait(m, "COMMAND_ACK", cond=lambda a: a.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE)
        assert ack.result == 0
        m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        assert _wait(m, "COMMAND_ACK", cond=lambda a: a.command == 400).result == 0
        m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 3)
        assert _wait(m, "COMMAND_ACK", cond=lambda a: a.command == 22).result == 0
        gpi = _wait(m, "GLOBAL_POSITION_INT", timeout=15,
                    cond=lambda g: g.get_srcComponent() == 1 and g.relative_alt > 2900)
        assert gpi is not None
        assert r.vehicle.gcs_beats
    finally:
        m.close()
    r.close()
    out = subprocess.run([sys.executable, os.path.join(VENV_BIN, "mavlogdump.py"), "--types", "COMMAND_ACK,HEARTBEAT",
                          str(tmp_path / "run.tlog")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "COMMAND_ACK" in out.stdout and "HEARTBEAT" in out.stdout
    assert "MAV_TYPE_GCS" in out.stdout or "type : 6" in out.stdout or "'type': 6" in out.stdout or "6," in out.stdout


def test_tcp_server_like_sitl(live):
    port = free_tcp_port()
    live(tcp_port=port)
    m = None
    t0 = time.monotonic()
    while m is None and time.monotonic() - t0 < 10:
        try:
            m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255, retries=0)
        except Exception:
            time.sleep(0.1)
    try:
        assert m.wait_heartbeat(timeout=10) is not None
        m.param_fetch_one("RTL_ALT")
        pv = _wait(m, "PARAM_VALUE", cond=lambda p: p.param_id == "RTL_ALT")
        assert pv is not None and pv.param_value == 1000
    finally:
        m.close()


def test_two_outputs_both_served(live):
    p1, p2 = free_udp_port(), free_udp_port()
    a, b = _conn(f"udpin:127.0.0.1:{p1}"), _conn(f"udpin:127.0.0.1:{p2}")
    try:
        live(outs=[("127.0.0.1", p1), ("127.0.0.1", p2)])
        assert a.wait_heartbeat(timeout=10) and b.wait_heartbeat(timeout=10)
        # each GCS is answered on its own link
        b.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        assert _wait(b, "AUTOPILOT_VERSION") is not None
        assert _wait(a, "AUTOPILOT_VERSION", timeout=1.0) is None
    finally:
        a.close()
        b.close()


def test_speedup_max_runs_faster_and_keeps_serving(live):
    port = free_udp_port()
    m = _conn(f"udpin:127.0.0.1:{port}")
    try:
        r = live(outs=[("127.0.0.1", port)], speedup="max")
        assert m.wait_heartbeat(timeout=10)
        t0 = time.monotonic()
        s0 = r.vehicle.time_s
        n = 0
        # at least 1 s, up to 3 s until 50 messages came (this client shares the test process, and its
        # GIL, with the vehicle running flat out: on a loaded machine it parses slowly; it got 270-1400
        # a second here idle, and 37 in the first second once with the suite running beside other work)
        while (time.monotonic() - t0 < 1.0 or n <= 50) and time.monotonic() - t0 < 3.0:
            n += m.recv_match(blocking=True, timeout=0.1) is not None
        assert n > 50
        rate = (r.vehicle.time_s - s0) / (time.monotonic() - t0)
        assert rate > 5.0
        # (asked again each second as a GCS does over UDP: flat out, a loaded test process can let its
        # socket buffer overflow with the streams and lose a datagram)
        for _ in range(10):
            m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
            if _wait(m, "AUTOPILOT_VERSION", timeout=1.0) is not None:
                break
        else:
            raise AssertionError("no AUTOPILOT_VERSION in 10 requests")
    finally:
        m.close()


def test_realtime_pacing(live):
    r = live(outs=[], speedup=2.0)
    time.sleep(0.3)
    s0, t0 = r.vehicle.time_s, time.monotonic()
    time.sleep(1.5)
    rate = (r.vehicle.time_s - s0) / (time.monotonic() - t0)
    assert 1.6 < rate < 2.4


def test_sim_speedup_parameter_changes_the_pace_live(live):
    """SIM_SPEEDUP starts at --speedup; a PARAM_SET (here through the store, as the PARAM protocol
    does) re-paces the running simulation."""
    r = live(outs=[], speedup=2.0)
    assert r.vehicle.params["SIM_SPEEDUP"] == 2.0
    r.vehicle.params.set("SIM_SPEEDUP", 4.0, persist=False)
    time.sleep(0.3)
    s0, t0 = r.vehicle.time_s, time.monotonic()
    time.sleep(1.5)
    rate = (r.vehicle.time_s - s0) / (time.monotonic() - t0)
    assert 3.2 < rate < 4.8, rate
