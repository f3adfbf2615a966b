"""Real MAVSDK (pip mavsdk 4.x) against the bridge: connect, health, home, arm, takeoff, land."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import free_udp_port

pytest.importorskip("mavsdk")
CLIENT = os.path.join(os.path.dirname(__file__), "mavsdk_client.py")


def test_mavsdk_health_home_arm_takeoff_land(live):
    port = free_udp_port()
    r = live(outs=[("127.0.0.1", port)], speedup=2.0)
    p = subprocess.run([sys.executable, CLIENT, str(port)], capture_output=True, text=True, timeout=120)
    out = p.stdout
    assert p.returncode == 0 and "DONE" in out, out + p.stderr[-3000:]
    home = [line for line in out.splitlines() if line.startswith("HOME")][0].split()
    assert abs(float(home[1]) - r.vehicle.origin.lat0) < 1e-6
    assert any(c[0] == "takeoff" and abs(c[1] - 3.0) < 1e-6 for c in r.vehicle.calls)
