"""Faults set as ArduPilot SITL users set them: MAVProxy's console (``param set SIM_...``), unchanged, against
the vehicle over real UDP. What MAVProxy prints is what its user sees: the refusal of a value out of range,
ArduCopter's EKF failsafe texts and the mode change when the GPS is switched off in LOITER."""
from __future__ import annotations

import socket
import time

import pytest

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

pytestmark = pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(pred, timeout=60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_mavproxy_param_set_sim_gps_disable_in_loiter_shows_the_ekf_failsafe(tmp_path):
    port = _free_udp_port()
    v = build_vehicle(seed=0, state_dir=tmp_path / "state")
    con = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path)
    r = Runner(v, speedup=4.0, outs=[("127.0.0.1", port)])
    r.start()
    try:
        con.expect("Received", timeout=60)                       # its parameter download
        con.send("param set SIM_WIND_SPD 80")                     # out of range: refused, the range said
        con.expect("SIM_WIND_SPD: 80 outside [0, 50] m/s", timeout=20)
        assert v.params["SIM_WIND_SPD"] == 0.0
        con.send("mode guided")
        assert _wait(lambda: v.mode == Mode.GUIDED)
        con.send("arm throttle")
        con.expect("ARMED", timeout=30)
        con.send("takeoff 5")
        assert _wait(lambda: v.loop.state.pos[2] - v.home[2] > 4.5)
        con.send("mode loiter")
        assert _wait(lambda: v.mode == Mode.LOITER)
        con.send("param set SIM_GPS_DISABLE 1")
        con.expect("EKF variance", timeout=60)                    # 8 s of sim time later, ArduCopter's words
        con.expect("EKF Failsafe: changed to LAND Mode", timeout=20)
        assert _wait(lambda: v.mode == Mode.LAND, 20)
        assert _wait(lambda: not v.armed, 90)                     # landed without a position, disarmed
        con.send("param set SIM_GPS_DISABLE 0")
        con.expect("EKF3 IMU0 is using GPS", timeout=30)
    finally:
        con.close()
        r.close()
        assert r.error is None, r.error
