"""RC input from real clients over real UDP, the vehicle behind the real bridge in this process: MAVProxy's
``rc``, dronekit's channel overrides (its ``channel_overrides`` example unchanged, and the same protocol
path in our own client for CI without the checkout), MAVSDK-Python's manual control (its
``manual_control`` example unchanged, and our own client), a joystick streaming MANUAL_CONTROL at 25 Hz
as QGroundControl's does (our GroundClient), RC loss, and bad input: out-of-range and UINT16_MAX
values, another system's overrides, a 500 Hz stream. What the clients did is read back from the
vehicle's .tlog next to the wall time of what they printed or were told."""
from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import third_party
from pymavlink import mavutil

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from gcs_bridge.tlog import TlogWriter
from slung_sitl.testing import GroundClient, free_port
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available
from test_third_party_scripts import _tlog

L = mavutil.mavlink
CLIENTS = Path(__file__).parent / "clients"
RUN = Path(__file__).resolve().parents[1] / "third_party" / "run.py"
SITL_IDLE = {"1": 1500, "2": 1500, "3": 1000, "4": 1500, "5": 1800, "6": 1000, "7": 1000, "8": 1800}


@pytest.fixture
def vehicle_link(tmp_path):
    """start(speedup, **params) -> (vehicle, runner, port, tlog path): the real vehicle, UDP to ``port``."""
    made = []

    def start(speedup=1.0, **params):
        n = len(made)
        v = build_vehicle(seed=0, state_dir=tmp_path / f"state{n}")
        for k, val in params.items():
            v.params.set(k, val, persist=False)
        port = free_port()
        path = tmp_path / f"flight{n}.tlog"
        _WRITERS[str(path)] = w = TlogWriter(str(path))
        r = Runner(v, speedup=speedup, outs=[("127.0.0.1", port)], tlog=w)
        made.append(r)
        r.start()
        return v, r, port, path

    yield start
    for r in made:
        r.close()
        assert r.error is None, r.error


_WRITERS: dict[str, TlogWriter] = {}


def tlog(path):
    """(wall s, message) of every frame in the .tlog (written so far: flushed first)."""
    w = _WRITERS.get(str(path))
    if w is not None:
        w.flush()
    return _tlog(path)


def ours(log, kind):
    return [(w, m) for w, m in log if m.get_type() == kind and m.get_srcSystem() == 1 and m.get_srcComponent() == 1]


def alt_at(log, t):
    """The vehicle's GLOBAL_POSITION_INT relative altitude (m) last sent before wall time ``t``."""
    return [m.relative_alt / 1000.0 for w, m in ours(log, "GLOBAL_POSITION_INT") if w <= t][-1]


def _run(cmd, timeout):
    """Run ``cmd``; every printed line with its wall time; killed after ``timeout`` wall s (an example
    that loops for ever is stopped so; the lines are read by a thread, a silent script never blocks)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []

    def read():
        for line in p.stdout:
            lines.append((time.time(), line.rstrip("\n")))
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(timeout=10)
    reader.join(timeout=5)
    return p.returncode, lines


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")
def test_mavproxy_rc_3_1700_climbs_in_alt_hold_and_rc_3_1500_holds(vehicle_link, tmp_path):
    v, r, port, path = vehicle_link(2.0)
    mp = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path)
    try:
        mp.expect("Received", timeout=60)
        mp.send("rc 3 1500")
        mp.send("mode ALT_HOLD")
        mp.expect("ALT_HOLD", timeout=20)
        mp.send("arm throttle")
        mp.expect("ARMED", timeout=20)
        t_up = time.time()
        mp.send("rc 3 1700")                           # up: the pilot's take-off, then 0.64 m/s
        time.sleep(8.0)
        t_hold = time.time()
        mp.send("rc 3 1500")                           # mid-stick: holds
        time.sleep(7.0)
        t_end = time.time()
    finally:
        mp.close()
    log = tlog(path)
    assert alt_at(log, t_hold) > alt_at(log, t_up) + 3.0, (alt_at(log, t_up), alt_at(log, t_hold))
    held = [m.relative_alt / 1000.0 for w, m in ours(log, "GLOBAL_POSITION_INT") if t_hold + 2.0 <= w <= t_end]
    assert max(held) - min(held) < 0.3, held
    modes = {mavutil.mode_mapping_acm.get(m.custom_mode) for _, m in ours(log, "HEARTBEAT")}
    assert "ALT_HOLD" in modes and v.armed
    rc = [m for w, m in ours(log, "RC_CHANNELS") if w > t_up + 1.0]
    assert rc and rc[0].chan3_raw == 1700 and rc[-1].chan3_raw == 1500       # the vehicle reports what it flies


def test_our_dronekit_client_reads_its_overrides_back(vehicle_link):
    pytest.importorskip("dronekit")
    v, r, port, path = vehicle_link(1.0)
    p = subprocess.run([sys.executable, str(CLIENTS / "dronekit_rc_client.py"), str(port)], capture_output=True,
                       text=True, timeout=180)
    out = p.stdout
    assert p.returncode == 0 and "DONE" in out, out + p.stderr[-3000:]
    line = {ln.split(" ", 1)[0]: json.loads(ln.split(" ", 1)[1]) for ln in out.splitlines()
            if ln.split(" ", 1)[0] in ("BEFORE", "OVERRIDDEN", "RELEASED")}
    assert line["BEFORE"] == SITL_IDLE == line["RELEASED"]
    assert line["OVERRIDDEN"] == {**SITL_IDLE, "1": 1600, "3": 1200, "5": 1295}
    # the flight-mode switch (channel 5): 1295 us is FLTMODE2 (SITL's LAND); released, the receiver's
    # 1800 us is FLTMODE6 (STABILIZE), as in ArduPilot SITL
    modes = [mavutil.mode_mapping_acm.get(m.custom_mode) for _, m in ours(tlog(path), "HEARTBEAT")]
    assert modes[0] == "LOITER" and "LAND" in modes and modes[-1] == "STABILIZE", modes


def test_dronekits_channel_overrides_example_runs_unchanged_and_reads_the_channels(vehicle_link):
    pytest.importorskip("dronekit")
    script = third_party.script("dronekit", "channel_overrides/channel_overrides.py")
    v, r, port, path = vehicle_link(1.0)
    code, lines = _run([sys.executable, str(RUN), str(script), "--connect", f"udpin:127.0.0.1:{port}"], timeout=120)
    out = "\n".join(t for _, t in lines)
    assert code == 0 and out.rstrip().endswith("Completed"), out[-3000:]
    for ch, us in SITL_IDLE.items():                          # the channels as the vehicle reports them
        assert f" Ch{ch}: {us}" in out, out
    # dronekit sends the whole set of ch1..8 each time (a channel left out: 0, released), in this order.
    # dronekit2's close() stops its writer thread before the queue is drained, so on a busy machine the
    # last ones may never be sent: what arrived must be a prefix of them, applied as sent
    expected = [(0, 200, 0, 0, 0, 0, 0, 0), (0, 0, 300, 0, 0, 0, 0, 0), (110, 210, 310, 4100, 510, 610, 710, 810),
                (110, 0, 310, 4100, 510, 610, 710, 810), (110, 0, 0, 4100, 510, 610, 710, 810),
                (0, 0, 500, 0, 0, 0, 0, 0), (0,) * 8]
    time.sleep(1.0)                                            # (its datagrams read by the runner)
    log = tlog(path)
    got = [(w, tuple(getattr(m, f"chan{c}_raw") for c in range(1, 9))) for w, m in log
           if m.get_type() == "RC_CHANNELS_OVERRIDE"]
    assert got and [g for _, g in got] == expected[:len(got)], got
    t_last, last = got[-1]
    reported = next(m for w, m in ours(log, "RC_CHANNELS") if w > t_last + 0.1)   # within RC_OVERRIDE_TIME
    assert [getattr(reported, f"chan{c}_raw") for c in range(1, 9)] == [
        us or SITL_IDLE[str(c)] for c, us in enumerate(last, start=1)], (last, reported)
    if any(any(g) for _, g in got):                            # its 110..4100 us: taken as sent, said
        texts = "".join(m.text for w, m in ours(log, "STATUSTEXT"))        # (the 50-byte chunks joined)
        assert "outside 800..2200 us" in texts, texts


def test_our_mavsdk_client_flies_poshold_by_manual_control(vehicle_link):
    pytest.importorskip("mavsdk_grpc")
    v, r, port, path = vehicle_link(1.0, SYSID_MYGCS=245)    # MAVSDK's system id, as ArduPilot needs it
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    grpc_port = s.getsockname()[1]
    s.close()
    code, lines = _run([sys.executable, str(CLIENTS / "mavsdk_manual_client.py"), str(port), str(grpc_port)], timeout=180)
    out = "\n".join(t for _, t in lines)
    assert code == 0 and "DONE" in out, out
    log = tlog(path)
    t_rolled = next(t for t, ln in lines if ln == "OK rolled")
    t_pc = next(t for t, ln in lines if ln == "OK position control")
    modes = [mavutil.mode_mapping_acm.get(m.custom_mode) for w, m in ours(log, "HEARTBEAT") if w > t_pc]
    assert modes and set(modes[1:]) == {"POSHOLD"}, modes
    roll = [math.degrees(m.roll) for w, m in ours(log, "ATTITUDE") if t_pc < w < t_rolled]
    assert max(roll) > 8.0                                     # 0.6 of full right roll: leans right
    assert v.armed and not v.crash.crashed


def test_mavsdks_manual_control_example_runs_unchanged_and_flies_poshold(vehicle_link):
    """Its fixed ports (UDP 14540, gRPC 50051) moved to free ones by tests/third_party/run.py, so that it
    runs beside a QGC or MAVSDK holding them."""
    pytest.importorskip("mavsdk_grpc")
    script = third_party.script("mavsdk", "manual_control.py")
    v, r, port, path = vehicle_link(1.0, SYSID_MYGCS=245)    # MAVSDK's system id, as ArduPilot needs it
    grpc_port = free_port(socket.SOCK_STREAM)
    # it loops for ever on random inputs: 25 s of it (seeded, so the same inputs every run)
    code, lines = _run([sys.executable, str(RUN), "--seed", "1", "--mavsdk-grpc", "--mavsdk-ports", str(port),
                        str(grpc_port), str(script)], timeout=45)
    out = "\n".join(t for _, t in lines)
    assert "-- Starting manual control" in out, out
    assert v.mode == Mode.POSHOLD and v.armed and not v.crash.crashed, (v.mode, out)
    log = tlog(path)
    t_manual = next(t for t, ln in lines if ln.startswith("-- Starting manual control"))
    sticks = [m for w, m in log if m.get_type() == "MANUAL_CONTROL" and w > t_manual]
    assert len(sticks) > 100 and {m.get_srcSystem() for m in sticks} == {245}
    att = [(math.degrees(m.roll), math.degrees(m.pitch)) for w, m in ours(log, "ATTITUDE") if w > t_manual + 1.0]
    assert max(abs(r) for r, _ in att) > 10.0 and max(abs(p) for _, p in att) > 10.0   # its full sticks lean it


def test_a_joystick_at_25_hz_flies_loiter_and_when_it_stops_the_radio_failsafe_returns_home(vehicle_link):
    """MANUAL_CONTROL at 25 Hz as QGroundControl's joystick sends it: armed at mid-stick in LOITER the
    vehicle stays armed past DISARM_DELAY, the throttle takes off, the pitch stick flies it forward,
    released it holds; unplugged, RC_OVERRIDE_TIME (3 s of wall time) later: "Radio Failsafe", RTL."""
    v, r, port, path = vehicle_link(2.0, DISARM_DELAY=4)
    with GroundClient(f"udpin:127.0.0.1:{port}") as c:
        c.wait_heartbeat()
        c.start_heartbeat()
        js = c.joystick(25.0)
        c.wait_armable()
        c.arm()
        c.sleep(6.0)                                           # > DISARM_DELAY at mid-stick: still armed
        assert c.armed and v.landed
        js.set(z=800)
        c.wait_altitude(4.0, timeout=30)
        js.set(z=500, x=700)                                   # forward
        p0 = v.telemetry().pos_enu
        c.sleep(6.0)
        p1 = v.telemetry().pos_enu
        assert math.dist(p0[:2], p1[:2]) > 5.0
        js.set(x=0)
        c.sleep(8.0)
        p2 = v.telemetry().pos_enu
        c.sleep(3.0)
        assert math.dist(p2[:2], v.telemetry().pos_enu[:2]) < 0.5 and c.mode == "LOITER"
        js.stop()
        c.wait_statustext(r"^Radio Failsafe: RC override of channels 1, 2, 3, 4 stopped for RC_OVERRIDE_TIME 3 s",
                          timeout=30)
        c.wait_mode("RTL", timeout=10)
        assert js.sent > 100


def test_a_500_hz_stream_of_good_and_bad_overrides_neither_stalls_the_loop_nor_crashes(vehicle_link):
    v, r, port, path = vehicle_link(1.0)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect="ardupilotmega")
    gcs.wait_heartbeat(timeout=30)
    host, vport = next(iter(gcs.clients))                      # where the vehicle sends from
    other = mavutil.mavlink_connection(f"udpout:{host}:{vport}", source_system=7, dialect="ardupilotmega")
    beats, t0, sim0 = [], time.time(), v.time_s
    k = 0
    while time.time() - t0 < 5.0:
        k += 1
        pwm = 1400 + k % 200
        if k % 50 == 0:
            gcs.mav.rc_channels_override_send(1, 1, 4100, 65535, 0, 65535, 0, 0, 0, 0, *([65534] * 10))
        else:
            gcs.mav.rc_channels_override_send(1, 1, pwm, 65535, 1500, 65535, 0, 0, 0, 0, *([0] * 10))
        if k % 100 == 0:
            other.mav.rc_channels_override_send(1, 1, 1900, 1900, 1900, 1900, 0, 0, 0, 0, *([0] * 10))
        while True:
            m = gcs.recv_match(type="HEARTBEAT", blocking=False)
            if m is None:
                break
            if m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
                beats.append(time.time())
        time.sleep(0.002)
    wall = time.time() - t0
    gcs.mav.rc_channels_override_send(1, 1, 1555, 65535, 1500, 65535, 0, 0, 0, 0, *([0] * 10))
    time.sleep(0.5)
    assert k > 1500                                            # ~500 Hz sent
    assert v.time_s - sim0 > 0.8 * wall, (v.time_s - sim0, wall)   # the loop kept pace
    gaps = [b - a for a, b in zip([t0] + beats, beats)]
    assert beats and max(gaps) < 2.0, gaps                     # the 1 Hz heartbeat never stalled
    assert round(v.rc.pulses[0] * 1e6) == 1555 and round(v.rc.pulses[2] * 1e6) == 1500   # the last applied
    assert round(v.rc.pulses[1] * 1e6) == 1500                 # UINT16_MAX: left as it was (the receiver's)
    gcs.close()
    other.close()
    log = tlog(path)
    texts = "".join(m.text for w, m in ours(log, "STATUSTEXT"))        # (the 50-byte chunks joined)
    assert "RC override ignored: from system 7, SYSID_MYGCS is 255" in texts, texts
    assert "4100 us outside 800..2200 us" in texts, texts
    assert r.core.stats["handler_errors"] == 0
