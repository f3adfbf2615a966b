"""The bridge in front of the real vehicle (autopilot.sitl.build_vehicle), when it is available:
pymavlink takeoff, the real MAVSDK client, and the `slung-sitl run` command line."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from conftest import free_udp_port

sitl = pytest.importorskip("autopilot.sitl")
L = mavutil.mavlink
CLIENT = os.path.join(os.path.dirname(__file__), "mavsdk_client.py")
CLI = os.path.join(os.path.dirname(sys.executable), "slung-sitl")


def _cmd(m, c, *p, timeout=5.0):
    p = list(p) + [0] * (7 - len(p))
    m.mav.command_long_send(1, 1, c, 0, *p)
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        a = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if a is not None and a.command == c:
            return a.result
    return None


@pytest.fixture
def real(live, tmp_path):
    def make(speedup=2.0):
        port = free_udp_port()
        v = sitl.build_vehicle(seed=0, state_dir=tmp_path)
        return port, live(outs=[("127.0.0.1", port)], speedup=speedup, vehicle=v)
    return make


def test_real_vehicle_guided_takeoff(real):
    port, r = real(speedup=2.0)
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    try:
        assert m.wait_heartbeat(timeout=10)
        t0 = time.monotonic()
        ok = False
        while time.monotonic() - t0 < 30 and not ok:
            m.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            ss = m.recv_match(type="SYS_STATUS", blocking=True, timeout=1)
            ok = ss is not None and bool(ss.onboard_control_sensors_health & L.MAV_SYS_STATUS_PREARM_CHECK)
        assert ok, "never ready to arm"
        assert _cmd(m, L.MAV_CMD_DO_SET_MODE, 1, 4) == 0
        assert _cmd(m, L.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert _cmd(m, L.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3) == 0
        t0 = time.monotonic()
        g = None
        while time.monotonic() - t0 < 30:
            m.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            g = m.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1)
            if g is not None and g.get_srcComponent() == 1 and g.relative_alt > 2500:
                break
        assert g is not None and g.relative_alt > 2500
        assert r.core.stats["handler_errors"] == 0
    finally:
        m.close()


def test_real_vehicle_mavsdk(real):
    pytest.importorskip("mavsdk")
    port, r = real(speedup=2.0)
    p = subprocess.run([sys.executable, CLIENT, str(port)], capture_output=True, text=True, timeout=150)
    assert p.returncode == 0 and "DONE" in p.stdout, p.stdout + p.stderr[-3000:]


@pytest.mark.skipif(not os.path.exists(CLI), reason="console script not installed")
def test_cli_run_smoke(tmp_path):
    port = free_udp_port()
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    proc = subprocess.Popen([CLI, "run", "--out", f"udp:127.0.0.1:{port}", "--duration", "6",
                             "--state-dir", str(tmp_path), "--tlog", str(tmp_path / "cli.tlog")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        hb = m.wait_heartbeat(timeout=20)
        assert hb is not None and hb.autopilot == L.MAV_AUTOPILOT_ARDUPILOTMEGA
    finally:
        m.close()
        try:
            out, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out
    assert (tmp_path / "cli.tlog").stat().st_size > 0
