"""The winch driven by clients nobody here wrote, over real UDP, against the real vehicle with a drum
(``plant: winch: {enabled: 1}``): MAVSDK-Python's winch plugin (our client, tests/system/clients/
mavsdk_winch_client.py: the protocol path CI tests), MAVSDK-Python's own ``examples/winch.py`` unchanged
(third_party: a checkout, or skipped), and MAVProxy's ``wp load`` of a mission with DO_WINCH items flown
in AUTO. What the vehicle did is read back from its .tlog."""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import third_party
from pymavlink import mavutil
from vehicle_links import tlog_messages, vehicle_link  # noqa: F401  (the fixture)

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from gcs_bridge.tlog import TlogWriter
from slung_sitl.testing import free_port
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

L = mavutil.mavlink
CLIENTS = Path(__file__).resolve().parent / "clients"
RUN = Path(__file__).resolve().parents[1] / "third_party" / "run.py"
WINCH = L.MAV_COMP_ID_WINCH


WINCH_CONFIG = "plant:\n  winch: {enabled: 1, max_length: 12.0}\n"


def _winch_vehicle(tmp_path):
    cfg = tmp_path / "winch.yaml"
    cfg.write_text(WINCH_CONFIG)
    return build_vehicle(str(cfg), seed=0, state_dir=tmp_path / "state")


def _tlog(path):
    return [m for _, m in tlog_messages(path)]


@pytest.fixture
def winch_link(vehicle_link, tmp_path):
    """start(speedup) -> (vehicle with a drum, runner, port), every frame in tmp_path/flight.tlog."""
    def start(speedup):
        cfg = tmp_path / "winch.yaml"
        cfg.write_text(WINCH_CONFIG)
        return vehicle_link(speedup, config=str(cfg), tlog=TlogWriter(str(tmp_path / "flight.tlog")))
    return start


def test_mavsdk_winch_plugin(winch_link, tmp_path):
    pytest.importorskip("mavsdk_grpc")
    v, r, port = winch_link(2.0)
    p = subprocess.run([sys.executable, str(CLIENTS / "mavsdk_winch_client.py"), str(port),
                        str(free_port(socket.SOCK_STREAM))], capture_output=True, text=True, timeout=300)
    out = p.stdout
    assert p.returncode == 0 and "DONE" in out, out + p.stderr[-3000:]
    assert "STATUS 0.25 True True" in out                                 # healthy, fully retracted at start
    assert "REFUSED beyond_drum FAILED" in out and "REFUSED deliver FAILED" in out, out  # (MAVSDK: DENIED -> FAILED)
    length = float(next(line.split()[1] for line in out.splitlines() if line.startswith("LENGTH ")))
    assert abs(length - 2.25) < 0.02
    r.close()
    log = _tlog(tmp_path / "flight.tlog")
    cmds = [m for m in log if m.get_type() == "COMMAND_LONG" and m.command == L.MAV_CMD_DO_WINCH]
    assert cmds and all(m.target_component == WINCH for m in cmds)        # MAVSDK's plugin: the component
    acks = [m for m in log if m.get_type() == "COMMAND_ACK" and m.command == L.MAV_CMD_DO_WINCH]
    assert acks and all(m.get_srcComponent() == WINCH for m in acks)
    assert [m.result for m in acks].count(L.MAV_RESULT_DENIED) == 2
    texts = "".join(m.text for m in log if m.get_type() == "STATUSTEXT")    # (50-character chunks joined)
    assert "beyond the drum (0.25..12 m)" in texts and "action (param2) DELIVER is not supported here" in texts
    assert sorted({int(m.param2) for m in cmds}) == [0, 1, 2, 4, 5, 6, 9]
    speeds = [m.speed for m in log if m.get_type() == "WINCH_STATUS"]
    assert max(speeds) == pytest.approx(0.5, abs=1e-3) and min(speeds) == pytest.approx(-1.0, abs=1e-3)


@pytest.fixture
def fixed_ports():
    third_party.need_mavsdk_example_ports()


def test_mavsdk_winch_example_runs_unchanged(tmp_path, fixed_ports):
    """MAVSDK-Python's examples/winch.py as published: it connects on udpin 14540, sends LOAD_PAYLOAD
    (instance 1) to the winch component and stays connected; with the line paid out to 3 m in a hover
    first, the drum reels it back to the length the canister was loaded at (cable.length, 0.25 m)."""
    pytest.importorskip("mavsdk_grpc")
    script = third_party.script("mavsdk", "winch.py")
    v = _winch_vehicle(tmp_path)
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(8.0).ok
    v.advance(12.0)
    assert v.do_winch(1, 1, 2.75, 0).ok
    v.advance(8.0)
    assert abs(v.telemetry().winch.line_length - 3.0) < 0.01
    r = Runner(v, speedup=1.0, outs=[("127.0.0.1", 14540)], tlog=TlogWriter(str(tmp_path / "example.tlog")))
    r.start()
    p = subprocess.Popen([sys.executable, str(RUN), "--mavsdk-grpc", str(script)], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        end = time.monotonic() + 90
        for line in p.stdout:                  # it loops for ever: stop it once it stays connected
            lines.append(line.rstrip("\n"))
            if line.startswith("Staying connected") or time.monotonic() > end:
                break
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and v.telemetry().winch.line_length > 0.26:
            time.sleep(0.2)
    finally:
        p.kill()
        p.wait()
        r.close()
        assert r.error is None, r.error
    out = "\n".join(lines)
    assert "-- Winch action: load payload" in out and "Staying connected" in out and "Error" not in out, out
    log = _tlog(tmp_path / "example.tlog")
    cmd = [m for m in log if m.get_type() == "COMMAND_LONG" and m.command == L.MAV_CMD_DO_WINCH]
    assert [(m.target_component, m.param1, m.param2) for m in cmd][:1] == [(WINCH, 1.0, 9.0)]
    ack = [m for m in log if m.get_type() == "COMMAND_ACK" and m.command == L.MAV_CMD_DO_WINCH]
    assert ack and ack[0].get_srcComponent() == WINCH and ack[0].result == L.MAV_RESULT_ACCEPTED
    assert abs(v.telemetry().winch.line_length - 0.25) < 0.012


def _wpl(path, v):
    """Take-off to 8 m; DO_WINCH +3 m; a waypoint 30 m east; DO_WINCH RATE_CONTROL -0.5 m/s; loiter 8 s;
    DO_WINCH RELAXED; RTL."""
    o = v.origin
    east = o.to_geodetic(30.0, 0.0, 0.0)
    rows = [(0, 1, 0, 16, 0, 0, 0, 0, o.lat0, o.lon0, o.alt0), (1, 0, 3, 22, 0, 0, 0, 0, 0, 0, 8),
            (2, 0, 2, 42600, 1, 1, 3.0, 0, 0, 0, 0), (3, 0, 3, 16, 0, 0, 0, 0, east[0], east[1], 8),
            (4, 0, 2, 42600, 1, 2, 0, -0.5, 0, 0, 0), (5, 0, 3, 19, 8, 0, 0, 0, east[0], east[1], 8),
            (6, 0, 2, 42600, 1, 0, 0, 0, 0, 0, 0), (7, 0, 2, 20, 0, 0, 0, 0, 0, 0, 0)]
    path.write_text("QGC WPL 110\n" + "".join("\t".join(str(x) for x in r) + "\t1\n" for r in rows))


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")
def test_mavproxy_wp_load_of_do_winch_items_flown_in_auto(winch_link, tmp_path):
    """MAVProxy's `long DO_WINCH` (to the autopilot) answered; `wp load` of three DO_WINCH items stored as
    sent and flown in AUTO: paid out 3 m at WINCH_RATE_MAX, reeled in at 0.5 m/s, relaxed, RTL."""
    v, r, port = winch_link(5.0)
    wpl = tmp_path / "winch.waypoints"
    _wpl(wpl, v)
    mp = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path)
    try:
        mp.expect("Received", timeout=60)
        # MAVProxy's `long`: DO_WINCH to the autopilot, ArduCopter's way; a component's action refused
        mp.send("long DO_WINCH 1 9 0 0")
        mp.expect("LOAD_PAYLOAD is not supported here", timeout=20)
        mp.send("long DO_WINCH 1 0 0 0")
        mp.expect("Got COMMAND_ACK: DO_WINCH: ACCEPTED", timeout=20)
        mp.send(f"wp load {wpl}")
        mp.expect("Sent all", timeout=30)
        mp.send("mode guided")
        mp.expect("GUIDED", timeout=20)
        mp.send("arm throttle")
        mp.expect("ARMED", timeout=20)
        mp.send("mode auto")
        mp.expect("DISARMED", timeout=240)
    finally:
        mp.close()
        r.close()
    assert [(int(i.command), i.param2) for i in v.get_mission() if int(i.command) == 42600] == \
        [(42600, 1.0), (42600, 2.0), (42600, 0.0)]                        # stored as uploaded
    log = _tlog(tmp_path / "flight.tlog")
    ws = [m for m in log if m.get_type() == "WINCH_STATUS"]
    assert max(m.line_length for m in ws) == pytest.approx(3.25, abs=0.02)   # paid out 3 m in flight
    assert max(m.speed for m in ws) == pytest.approx(1.0, abs=1e-3)          # at WINCH_RATE_MAX
    assert min(m.speed for m in ws) == pytest.approx(-0.5, abs=1e-3)         # reeled in at 0.5 m/s
    assert ws[-1].status & L.MAV_WINCH_STATUS_FULLY_RETRACTED and not ws[-1].status & L.MAV_WINCH_STATUS_CLUTCH_ENGAGED
    texts = "".join(m.text for m in log if m.get_type() == "STATUSTEXT")
    assert "LOAD_PAYLOAD is not supported here" in texts and "skipped" not in texts and "Winch: length" not in texts
