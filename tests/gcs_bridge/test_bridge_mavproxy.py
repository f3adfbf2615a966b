"""Real MAVProxy (1.8.75, default modules, driven through its console on a pipe) against the bridge."""
from __future__ import annotations

import time

import pytest

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from conftest import free_udp_port
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

pytestmark = pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")


def _wait(pred, timeout=20.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("which", ["fake", "real"])
def test_mavproxy_params_modes_takeoff_land_and_waypoints(live, tmp_path, which):
    port = free_udp_port()
    con = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path)
    try:
        vehicle = None
        if which == "real":
            vehicle = build_vehicle(state_dir=tmp_path / "real")
        r = live(outs=[("127.0.0.1", port)], speedup=2.0, vehicle=vehicle)
        v = r.vehicle

        def alt():
            return v.loop.state.pos[2] - v.home[2] if which == "real" else v.pos[2]

        def mission():
            return v.get_mission() if which == "real" else v.mission
        t0 = time.monotonic()
        line = con.expect("Received", timeout=30)          # param download (FTP first, as for ArduPilot)
        assert f"{len(v.params)} parameters (ftp)" in line, line
        assert time.monotonic() - t0 < 20
        for attempt in range(3):   # MAVProxy may still be busy with a second parameter fetch
            con.send("param show RTL_ALT")
            try:
                con.expect("RTL_ALT", timeout=10)
                break
            except AssertionError:
                if attempt == 2:
                    raise
        con.send("param set RTL_ALT 1200")
        assert _wait(lambda: v.params["RTL_ALT"] == 1200)
        con.send("mode guided")
        assert _wait(lambda: v.mode == Mode.GUIDED)
        con.send("arm throttle")
        con.expect("ARMED")
        con.send("takeoff 5")
        con.expect("NAV_TAKEOFF: ACCEPTED")
        assert _wait(lambda: alt() > 4.8, timeout=20)
        con.send("mode land")
        assert _wait(lambda: v.mode == Mode.LAND)
        assert _wait(lambda: not v.armed, timeout=30)
        # mission round trip through a QGC WPL 110 file
        lat, lon = v.origin.lat0, v.origin.lon0
        wpl = tmp_path / "m.waypoints"
        wpl.write_text("QGC WPL 110\n"
                       f"0\t1\t0\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t488.0\t1\n"
                       f"1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10.0\t1\n"
                       f"2\t0\t3\t16\t0\t0\t0\t0\t{lat + 1e-4:.7f}\t{lon + 1e-4:.7f}\t15.0\t1\n"
                       f"3\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\n")
        con.send(f"wp load {wpl}")
        con.expect("Loaded 4 waypoints", timeout=30)
        assert _wait(lambda: len(mission()) == 4)
        assert abs(mission()[2].x - (lat + 1e-4)) < 1e-6 and mission()[2].z == 15.0
        con.send("wp list")
        con.expect("Saved 4 waypoints", timeout=30)
    finally:
        con.close()
