"""Hardening over real UDP, the vehicle as `slung-sitl run` in its own process.

* Issue 10, hole 3: a 3,000/s PARAM_SET flood from a second peer for 15 s while hovering tripped the
  GCS failsafe (RTL) although the real GCS kept beating, and every set rewrote and fsynced the
  parameter file. Now: per-peer datagram budget, coalesced saves: no failsafe, the last value persists.
* Hole 5: a PARAM_SET on a state dir that cannot be written was in force but never saved, silently;
  now a STATUSTEXT at ERROR says so and SYS_STATUS reports the storage (LOGGING bit) unhealthy.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time

from slung_sitl.testing import SitlVehicle, mavlink

FLOOD = textwrap.dedent("""
    import socket, sys, time
    from pymavlink.dialects.v20 import ardupilotmega as mav
    host, port, rate, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))                     # a second peer: its own source port
    enc = mav.MAVLink(None, 250, 190)
    frames = [enc.param_set_encode(1, 1, b"WPNAV_SPEED", 100.0 + i % 900, mav.MAV_PARAM_TYPE_REAL32).pack(enc)
              for i in range(1000)]
    t0 = time.monotonic(); n = 0
    while time.monotonic() - t0 < seconds:
        due = int((time.monotonic() - t0) * rate)
        while n < due:
            s.sendto(frames[n % 1000], (host, port)); n += 1
        time.sleep(0.001)
    time.sleep(1.5)                              # then the last value, once the budget has refilled
    s.sendto(enc.param_set_encode(1, 1, b"WPNAV_SPEED", 777.0, mav.MAV_PARAM_TYPE_REAL32).pack(enc), (host, port))
    print(n, flush=True)
""")


def _hover(client):
    client.wait_heartbeat(20)
    client.start_heartbeat()
    client.wait_armable(30)
    client.set_mode("GUIDED")
    client.arm()
    assert client.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == mavlink.MAV_RESULT_ACCEPTED


def test_a_param_set_flood_from_a_second_peer_trips_no_failsafe_and_the_last_value_persists(tmp_path):
    state = tmp_path / "state"
    vehicle = SitlVehicle(state, speedup=1, wait_armable=False).start()
    client = vehicle.client()
    flood = None
    try:
        _hover(client)
        time.sleep(1.0)
        vhost, vport = next(iter(client.conn.clients))        # the vehicle's socket (udpin learns it)
        flood = subprocess.Popen([sys.executable, "-c", FLOOD, vhost, str(vport), "3000", "15"],
                                 stdout=subprocess.PIPE, text=True)
        modes = set()
        t0 = time.monotonic()
        while flood.poll() is None and time.monotonic() - t0 < 40:
            hb = client.recv({"HEARTBEAT"}, 1.0, cond=lambda m: m.get_srcComponent() == 1)
            if hb is not None:
                modes.add(hb.custom_mode)
        sent = int(flood.communicate(timeout=10)[0].split()[0])
        assert sent >= 40000                                   # ~3,000/s for 15 s
        time.sleep(1.5)
        texts = [t for _, _, t in client.texts]
        assert not any("failsafe" in t.lower() for t in texts), texts[-10:]
        assert modes == {4}, modes                             # GUIDED throughout: no RTL
    finally:
        if flood is not None and flood.poll() is None:
            flood.kill()
        vehicle.stop()                                         # SIGTERM: the saves are flushed
    assert json.loads((state / "params.json").read_text())["WPNAV_SPEED"] == 777.0
    assert not [p.name for p in state.iterdir() if p.name.endswith(".tmp")]


def test_a_param_set_that_cannot_be_saved_says_so_and_marks_storage_unhealthy(tmp_path):
    state = tmp_path / "state"
    state.mkdir()
    (state / "params.json").mkdir()            # cannot be replaced by a file, even by root
    vehicle = SitlVehicle(state, speedup=1, wait_armable=False).start()
    client = vehicle.client()
    try:
        client.wait_heartbeat(20)
        client.start_heartbeat()
        assert client.set_param("WPNAV_SPEED", 450) == 450
        err = client.recv({"STATUSTEXT"}, 5.0, cond=lambda m: "Parameters not saved" in m.text)
        assert err is not None and err.severity == mavlink.MAV_SEVERITY_ERROR and "params.json" in err.text
        bit = mavlink.MAV_SYS_STATUS_LOGGING
        ss = client.recv({"SYS_STATUS"}, 5.0)
        assert ss.onboard_control_sensors_present & bit and not ss.onboard_control_sensors_health & bit
    finally:
        vehicle.stop()
