"""Scripts nobody here wrote, run unchanged against the real vehicle behind the real bridge and UDP (in
this process, the script in its own): dronekit's ``guided_set_speed_yaw`` example (with its one
pymavlink fix: the degE7 of SET_POSITION_TARGET_GLOBAL_INT as ints), MAVSDK-Python's
``offboard_attitude`` example and MAVProxy's ``land``. The scripts are their projects' own, not kept here:
``third_party.script`` finds a checkout (DRONEKIT_EXAMPLES, MAVSDK_EXAMPLES; tests/third_party/README.md) or
skips. What they did is read back from the vehicle's .tlog
(every frame sent and received, with its wall time) next to the wall time of each line they printed.
"""
from __future__ import annotations

import math
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import third_party
from vehicle_links import tlog_messages
from pymavlink import mavutil

from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from gcs_bridge.tlog import TlogWriter
from slung_sitl.testing import free_port
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

L = mavutil.mavlink
RUN = Path(__file__).resolve().parents[1] / "third_party" / "run.py"


_tlog = tlog_messages


def _run(cmd, timeout):
    """Run ``cmd``; every printed line with the wall time it came. Returns (returncode, [(t, line)])."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    end = time.monotonic() + timeout
    try:
        for line in p.stdout:
            lines.append((time.time(), line.rstrip("\n")))
            if time.monotonic() > end:
                p.kill()
                break
        p.wait(timeout=max(1.0, end - time.monotonic()))
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
    return p.returncode, lines


def _at(lines, text):
    return next(t for t, line in lines if line.startswith(text))


def _heading_at(log, t):
    """The vehicle's VFR_HUD heading (deg) last sent before wall time ``t``."""
    hdg = [(w, m.heading) for w, m in log if m.get_type() == "VFR_HUD" and m.get_srcSystem() == 1 and w <= t]
    return hdg[-1][1]


def _off(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


# the script's waits are wall-clock sleeps sized for real time; with its clock scaled to the vehicle's
# pace (tests/third_party/run.py --clock) its legs are the legs it means at any speed-up; at 20x its 2 s
# polls of the distance still see every approach (the GCS's streams reach it at 50 msg/s of wall time)
DRONEKIT_SPEEDUP = 20.0


def test_dronekit_guided_set_speed_yaw_runs_unchanged(tmp_path):
    pytest.importorskip("dronekit")
    src = third_party.script("dronekit", "guided_set_speed_yaw/guided_set_speed_yaw.py").read_text()
    fix = {"        aLocation.lat*1e7, # lat_int": "        int(aLocation.lat*1e7), # lat_int",
           "        aLocation.lon*1e7, # lon_int": "        int(aLocation.lon*1e7), # lon_int"}
    for a, b in fix.items():               # the pymavlink int fix: pymavlink packs int32 fields from ints only
        assert src.count(a) == 1
        src = src.replace(a, b)
    script = tmp_path / "guided_set_speed_yaw.py"
    script.write_text(src)
    v = build_vehicle(seed=0, state_dir=tmp_path / "state")
    port = free_port()
    tlog = TlogWriter(str(tmp_path / "flight.tlog"))
    r = Runner(v, speedup=DRONEKIT_SPEEDUP, outs=[("127.0.0.1", port)], tlog=tlog)
    r.start()
    try:
        code, lines = _run([sys.executable, str(RUN), "--clock", str(DRONEKIT_SPEEDUP), str(script),
                            "--connect", f"udpin:127.0.0.1:{port}"], timeout=400)
    finally:
        r.close()
        assert r.error is None, r.error
    out = "\n".join(line for _, line in lines)
    log = _tlog(tmp_path / "flight.tlog")
    # the ROI: flying north to N50 E0 then east to N50 E50, the nose stays on the ROI set near home; then
    # on the one set at N50 E50 while flying back south to N0 E50
    for leg_end, heading in (("North 50m, East 50m", 180.0), ("North 0m, East 50m", 225.0),
                             ("North 0m, East 0m", 0.0),
                             # CONDITION_YAW: at the end of each velocity leg the nose is where it put it
                             # (except the first: its first velocity target after the position targets
                             # resets the yaw, as ArduCopter's GUIDED sub-mode change does)
                             ("Yaw 0 absolute", 270.0), ("Yaw 90 absolute", 0.0), ("DIAMOND path", 90.0),
                             ("Yaw 90 relative", 225.0), ("Set new home location", 315.0)):
        assert _off(_heading_at(log, _at(lines, leg_end)), heading) < 10.0, (leg_end, _heading_at(log, _at(lines, leg_end)))
    assert sum(line == "Reached target" for _, line in lines) == 6        # the two triangles' corners
    assert code == 0 and out.rstrip().endswith("Completed"), out[-3000:]
    assert v.mode == "LAND"


def test_mavsdk_offboard_attitude_runs_unchanged(tmp_path):
    """MAVSDK-Python's example as published (udpin://0.0.0.0:14540, mavsdk_server on gRPC 50051; both
    moved to free ports by run.py --mavsdk-ports, the script unchanged: on a shared machine another
    mavsdk_server on 14540 took half the vehicle's datagrams and the arming failed): arm, offboard
    (GUIDED), 70 % thrust up, roll +-30 deg at 60 %, hover, stop (hold), land. Before: its ~160
    SET_ATTITUDE_TARGET were dropped silently and it never left the ground."""
    pytest.importorskip("mavsdk_grpc")
    v = build_vehicle(seed=0, state_dir=tmp_path / "state")
    tlog = TlogWriter(str(tmp_path / "flight.tlog"))
    port, grpc = free_port(), free_port(socket.SOCK_STREAM)
    r = Runner(v, speedup=1.0, outs=[("127.0.0.1", port)], tlog=tlog)   # its waits: 2 s legs of real time
    r.start()
    try:
        code, lines = _run([sys.executable, str(RUN), "--mavsdk-grpc", "--mavsdk-ports", str(port), str(grpc),
                            str(third_party.script("mavsdk", "offboard_attitude.py"))], timeout=120)
        time.sleep(1.0)
    finally:
        r.close()
        assert r.error is None, r.error
    out = "\n".join(line for _, line in lines)
    assert code == 0 and "-- Stopping offboard" in out and "failed" not in out, out
    log = _tlog(tmp_path / "flight.tlog")
    targets = [m for _, m in log if m.get_type() == "SET_ATTITUDE_TARGET"]
    assert len(targets) > 100
    ours = [(w, m) for w, m in log if m.get_srcSystem() == 1 and m.get_srcComponent() == 1]
    modes = [mavutil.mode_mapping_acm.get(m.custom_mode) for _, m in ours if m.get_type() == "HEARTBEAT"]
    assert "GUIDED" in modes and modes[-1] == "LAND"
    t_up, t_roll, t_back, t_hover = (_at(lines, s) for s in ("-- Go up", "-- Roll 30", "-- Roll -30", "-- Hover"))
    alt = [(w, m.relative_alt / 1000.0) for w, m in ours if m.get_type() == "GLOBAL_POSITION_INT"]
    assert max(a for w, a in alt if w < t_roll) < 0.2 + min(a for w, a in alt if w < t_up) + 1.5
    assert max(a for w, a in alt if w < t_hover) > 1.0                      # it took off on the thrust
    roll = [(w, math.degrees(m.roll)) for w, m in ours if m.get_type() == "ATTITUDE"]
    assert max(d for w, d in roll if t_roll < w < t_back) > 25.0              # rolled right
    assert min(d for w, d in roll if t_back < w < t_hover) < -25.0            # and left
    # the targets sent before offboard.start() switched to GUIDED are refused (said once: "needs GUIDED");
    # none after it
    t_guided = next(w for w, m in ours if m.get_type() == "HEARTBEAT" and m.custom_mode == 4)
    texts = [m.text for w, m in ours if m.get_type() == "STATUSTEXT" and w > t_guided]
    assert not any("ignored" in t for t in texts), texts


def _waypoints(path, v):
    """A .waypoints file (QGC WPL 110): take-off, out 60 m north, loiter there; DO_LAND_START, a
    waypoint and a landing 15 m east / 5 m north of home."""
    o = v.origin
    far = o.to_geodetic(0.0, 60.0, 0.0)
    land = o.to_geodetic(15.0, 5.0, 0.0)
    rows = [(0, 1, 0, 16, 0, 0, 0, 0, o.lat0, o.lon0, o.alt0), (1, 0, 3, 22, 0, 0, 0, 0, 0, 0, 6),
            (2, 0, 3, 16, 0, 0, 0, 0, far[0], far[1], 6), (3, 0, 3, 17, 0, 0, 0, 0, far[0], far[1], 6),
            (4, 0, 2, 189, 0, 0, 0, 0, 0, 0, 0), (5, 0, 3, 16, 0, 0, 0, 0, land[0], land[1], 6),
            (6, 0, 3, 21, 0, 0, 0, 0, land[0], land[1], 0)]
    path.write_text("QGC WPL 110\n" + "".join("\t".join(str(x) for x in r) + "\t1\n" for r in rows))


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")
def test_mavproxy_land_flies_the_missions_landing_sequence(tmp_path):
    """MAVProxy's `land` sends DO_LAND_START: the vehicle goes to AUTO_RTL, jumps to the mission's
    DO_LAND_START and lands where the sequence says (before: UNSUPPORTED)."""
    v = build_vehicle(seed=0, state_dir=tmp_path / "state")
    port = free_port()
    r = Runner(v, speedup=5.0, outs=[("127.0.0.1", port)])   # typing in wall time: DISARM_DELAY is 10 s of sim
    r.start()
    wpl = tmp_path / "m.waypoints"
    _waypoints(wpl, v)
    mp = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path)
    try:
        mp.expect("Received", timeout=60)
        mp.send(f"wp load {wpl}")
        mp.expect("Sent all", timeout=30)
        mp.send("mode guided")
        mp.expect("GUIDED", timeout=20)
        mp.send("arm throttle")
        mp.expect("ARMED", timeout=20)
        mp.send("mode auto")
        mp.expect("Mission: item 3 NAV_LOITER_UNLIM", timeout=90)
        mp.send("land")
        mp.expect("Landing sequence start", timeout=20)
        mp.expect("AUTO_RTL", timeout=20)
        mp.expect("DISARMED", timeout=120)
    finally:
        mp.close()
        r.close()
        assert r.error is None, r.error
    assert not v.armed and v.landed
    assert math.hypot(v.estimate.pos[0] - 15.0, v.estimate.pos[1] - 5.0) < 1.5
