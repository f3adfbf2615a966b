"""Fences and rally points with clients nobody here wrote, against the real vehicle behind the real bridge
and UDP (in this process; each client in its own):

* a flight: an AUTO mission whose leg strays into an exclusion polygon -> "Polygon fence breached" ->
  RTL to the nearest rally point, landed there (pymavlink through the test kit's GroundClient);
* MAVProxy 1.8.75's fence and rally modules: ``fence load`` (the file `slung-sitl plan --fence-out`
  wrote, and MAVProxy's own old "lat lon" list with its return point), ``fence list``, ``fence
  enable``, ``rally load``, ``rally list``;
* MAVSDK-Python's geofence plugin (``mavsdk_grpc``, its bundled mavsdk_server): a polygon and a circle
  uploaded, downloaded and cleared, ``mission_raw``'s rally points; its examples/geofence.py unchanged
  (its radius-0 "no circle" is refused by mavsdk_server itself: nothing reaches the vehicle);
* MAVSDK-Python's ``mission_import`` example unchanged, with its own ``example-mission.plan`` (a
  mission and two rally points, in Zurich: the vehicle's home is put there).
"""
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
from vehicle_links import vehicle_link  # noqa: F401  (the fixture)
import yaml
from pymavlink import mavutil

from gcs_bridge.tlog import TlogWriter
from mission.builtin import builtin_mission_yaml
from mission.formats import read_mission_file
from mission.geofence import GeoFence, RallyPoint, Zone, numbered
from mission.items import Cmd, Frame, MissionItem
from slung_sitl.cli import main as cli_main
from slung_sitl.testing import GroundClient
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

L = mavutil.mavlink
CLIENTS = Path(__file__).parent / "clients"


def _square(o, e0, n0, size, inclusion):
    return Zone(inclusion, tuple(o.to_geodetic(e, n, 0.0)[:2] for e, n in
                                 ((e0, n0), (e0 + size, n0), (e0 + size, n0 + size), (e0, n0 + size))))


def test_an_auto_mission_straying_into_an_exclusion_zone_returns_to_the_nearest_rally_point(vehicle_link):
    v, r, port = vehicle_link("max")
    o = v.origin
    fence = GeoFence(numbered((_square(o, -10.0, 25.0, 20.0, False),)))       # north of home, across the leg
    rally = [RallyPoint(*o.to_geodetic(15.0, 20.0, 0.0)[:2], 9.0), RallyPoint(*o.to_geodetic(-40.0, -10.0, 0.0)[:2], 9.0)]
    far = o.to_geodetic(0.0, 60.0, 0.0)
    mission = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=o.lat0, y=o.lon0, z=o.alt0),
               MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, x=o.lat0, y=o.lon0, z=6.0),
               MissionItem(2, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=far[0], y=far[1], z=6.0),
               MissionItem(3, Cmd.NAV_RETURN_TO_LAUNCH, Frame.MISSION)]
    c = GroundClient(f"udpin:127.0.0.1:{port}")
    try:
        c.wait_heartbeat(20)
        c.start_heartbeat()
        c.upload_mission(mission)
        c.upload_mission(fence.items(), mission_type=L.MAV_MISSION_TYPE_FENCE)
        c.upload_mission([p.item(i) for i, p in enumerate(rally)], mission_type=L.MAV_MISSION_TYPE_RALLY)
        c.set_param("FENCE_ENABLE", 1)
        c.wait_armable()
        c.start_mission()
        c.wait_statustext("Polygon fence breached", timeout=120)
        c.wait_mode("RTL", timeout=10)
        c.wait_statustext("RTL: landing at rally point 0", timeout=120)
        c.wait_landed(timeout=120)
        st = c.messages.get("FENCE_STATUS")
        assert st is not None and st.breach_count == 1
    finally:
        c.close()
    texts = " | ".join(t for _, _, t in c.texts)
    assert "Failsafe: Polygon fence breached (inside the exclusion polygon (items 0-3)" in texts, texts
    x, y, _ = v.loop.state.pos
    assert math.hypot(x - 15.0, y - 20.0) < 1.5, (x, y)         # landed at rally point 0, not at home
    assert not v.armed


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")
def test_mavproxy_fence_and_rally_modules(vehicle_link, tmp_path):
    v, r, port = vehicle_link(2.0)
    d = yaml.safe_load(builtin_mission_yaml())
    d["rally"] = [{"east_m": 10, "north_m": 12, "alt_m": 12}, {"east_m": -5, "north_m": -20, "alt_m": 9}]
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(d))
    fence_file, rally_file = tmp_path / "fence.txt", tmp_path / "rally.txt"
    assert cli_main(["plan", str(tmp_path / "m.yaml"), "-q", "--fence-pond", "--fence-out", str(fence_file),
                     "--rally-out", str(rally_file)]) == 0
    mp = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path)
    try:
        mp.expect("Received", timeout=60)                       # its parameter download
        if not any("fence present" in line for line in mp.log):  # SYS_STATUS: FENCE_TYPE's ceiling and circle
            mp.expect("fence present", timeout=20)
        mp.send(f"fence load {fence_file}")
        mp.expect("Loaded 48 fence items", timeout=20)
        mp.expect("Fence received", timeout=30)                 # the vehicle's STATUSTEXT
        assert len(v.get_fence()) == 48 and v.fence.fence.zones[0].inclusion
        mp.send("fence list")
        saved_fence = mp.expect("Saved 48 fence items", timeout=30).split(" to ")[-1].strip()
        mp.send("fence addhomecircle 250")                      # MAVProxy's home circle (5005), appended
        mp.expect("TYPE_FENCE: ACCEPTED", timeout=30)           # (MAVProxy prints a repeated text once in 2 s)
        assert len(v.get_fence()) == 49 and v.fence.fence.zones[-1].centre is None
        mp.send(f"rally load {rally_file}")
        mp.expect("Rally points received", timeout=30)
        assert [round(i.z, 3) for i in v.get_rally()] == [12.0, 9.0]
        mp.send("rally list")
        saved_rally = mp.expect("Saved 2 rally items", timeout=30).split(" to ")[-1].strip()
        mp.send("fence enable")
        mp.expect("fence enabled", timeout=20)                  # SYS_STATUS: enabled (FENCE_ACTION 1)
        assert v.fence.active == 7
        # MAVProxy's own old fence format: the return point, the vertices, the closing point
        o = v.origin
        pts = [(0, 0), (-60, -60), (60, -60), (60, 60), (-60, 60), (-60, -60)]
        old = tmp_path / "old_fence.txt"
        old.write_text("".join("%.7f %.7f\n" % o.to_geodetic(e, n, 0.0)[:2] for e, n in pts))
        mp.send(f"fence load {old}")
        mp.expect("TYPE_FENCE: ACCEPTED", timeout=30)
        assert [i.command for i in v.get_fence()] == [5000, 5001, 5001, 5001, 5001]
        assert v.fence.fence.return_point is not None
    finally:
        mp.close()
    # the files MAVProxy saved at `fence list` / `rally list` go into a plan: the vehicle's fence and
    # rally points, downloaded by MAVProxy, in a .plan for QGC
    out = tmp_path / "again.plan"
    (tmp_path / "plain.yaml").write_text(builtin_mission_yaml())          # (no fence, no rally points)
    assert cli_main(["plan", str(tmp_path / "plain.yaml"), "-q", "--fence", saved_fence, "--rally", saved_rally,
                     "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert [len(pg["polygon"]) for pg in doc["geoFence"]["polygons"]] == [48] and doc["geoFence"]["circles"] == []
    fence_file_rows = [r.split("\t") for r in fence_file.read_text().splitlines()[1:]]
    got = doc["geoFence"]["polygons"][0]["polygon"]
    assert len(got) == len(fence_file_rows) and all(     # the same vertices (MAVProxy saves them as "%f")
        abs(a - float(r[8])) < 6e-7 and abs(b - float(r[9])) < 6e-7 for (a, b), r in zip(got, fence_file_rows))
    assert [pt[2] for pt in doc["rallyPoints"]["points"]] == [12.0, 9.0]


def _grpc_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_mavsdk_geofence_plugin_polygon_and_circle(vehicle_link):
    pytest.importorskip("mavsdk_grpc")
    v, r, port = vehicle_link(2.0)
    p = subprocess.run([sys.executable, str(CLIENTS / "mavsdk_geofence_client.py"), str(port), str(_grpc_port())],
                       capture_output=True, text=True, timeout=240)
    out = p.stdout
    assert p.returncode == 0 and "DONE" in out, out + p.stderr[-3000:]
    uploaded = json.loads(next(line[9:] for line in out.splitlines() if line.startswith("UPLOADED ")))
    assert uploaded == [[5001, 4], [5001, 4], [5001, 4], [5001, 4], [5004, 10.0]]
    assert "REFUSED radius 0" in out and "KEPT 5" in out          # (mavsdk_server's own refusal: nothing sent)
    assert v.get_fence() == []                                    # cleared
    # mission_raw's rally points: what the vehicle stores is what MAVSDK sent and reads back
    stored = [[int(i.command), int(i.frame), round(i.x * 1e7), round(i.y * 1e7), float(i.z)] for i in v.get_rally()]
    rally = json.loads(next(line[6:] for line in out.splitlines() if line.startswith("RALLY [")))
    assert len(stored) == 2 and [s[2:] for s in stored] == [r[2:] for r in rally], (stored, rally)
    assert [r[0] for r in rally] == [5100, 5100] and [s[4] for s in stored] == [12.0, 9.0]
    assert "REFUSED far rally" in out and "RALLY KEPT 2" in out   # 1 km out, beyond RALLY_LIMIT_KM 0.3


@pytest.fixture
def fixed_ports():
    third_party.need_mavsdk_example_ports()


def test_mavsdk_mission_import_example_runs_unchanged_with_its_rally_points(vehicle_link, fixed_ports):
    pytest.importorskip("mavsdk_grpc")
    script = third_party.script("mavsdk", "mission_import.py")
    plan = json.loads((script.parent / "example-mission.plan").read_text())
    lat, lon, _ = plan["mission"]["plannedHomePosition"]
    v, r, port = vehicle_link(2.0, home=(lat, lon, 488.0, 0.0), port=14540)
    run = Path(__file__).resolve().parents[1] / "third_party" / "run.py"
    p = subprocess.run([sys.executable, str(run), "--mavsdk-grpc", str(script)], capture_output=True, text=True,
                       timeout=180, cwd=str(script.parent))
    assert p.returncode == 0 and "Mission uploaded" in p.stdout, p.stdout + p.stderr[-3000:]
    assert "6 mission items and2 rally items imported." in p.stdout
    assert [i.command for i in v.get_mission()] == [16, 22, 16, 16, 16, 20]
    rally = [(round(i.x, 7), round(i.y, 7), i.z, i.frame) for i in v.get_rally()]
    assert rally == [(round(la, 7), round(lo, 7), float(alt), 3) for la, lo, alt in plan["rallyPoints"]["points"]]


def test_mavsdk_geofence_example_runs_unchanged_and_its_radius_0_circle_never_leaves_mavsdk(vehicle_link,
                                                                                        fixed_ports, tmp_path):
    """MAVSDK-Python's examples/geofence.py as published: it waits for home, then uploads an inclusion
    square around it with, "so if you don't want to set the circular geofence", a circle of radius 0 at
    (0, 0). mavsdk_server refuses that itself (GeofenceError INVALID_ARGUMENT) and sends nothing: the
    vehicle's tlog has no MISSION_COUNT, the stored fence is unchanged. (ArduCopter would refuse the
    circle too, "Non-positive circle radius"; this vehicle's refusal of it is tested over pymavlink in
    test_bridge_fence_rally.py.) Its asyncio loop then lingers on mavsdk_server: the process is stopped
    once the error is out."""
    pytest.importorskip("mavsdk_grpc")
    script = third_party.script("mavsdk", "geofence.py")
    v, r, _ = vehicle_link(2.0, port=14540, tlog=TlogWriter(str(tmp_path / "flight.tlog")))
    run = Path(__file__).resolve().parents[1] / "third_party" / "run.py"
    p = subprocess.Popen([sys.executable, str(run), "--mavsdk-grpc", str(script)], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, cwd=str(script.parent))
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(p.stdout), daemon=True).start()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None and not any("GeofenceError" in x for x in lines):
        time.sleep(0.2)
    p.kill()
    p.wait(timeout=10)
    out = "".join(lines)
    assert "Fetching home location coordinates..." in out and "Uploading geofence..." in out, out[-3000:]
    assert "GeofenceError: INVALID_ARGUMENT" in out and "Geofence uploaded!" not in out, out[-3000:]
    r.close()                                                     # (the tlog complete)
    log = mavutil.mavlink_connection(str(tmp_path / "flight.tlog"))
    got = set()
    while (m := log.recv_match()) is not None:
        got.add(m.get_type())
    assert "HOME_POSITION" in got and "MISSION_COUNT" not in got, sorted(got)
    assert v.get_fence() == []


def test_the_builtin_sampling_mission_flies_inside_the_pond_fence(tmp_path):
    """The pond as the natural fence, flown: `slung-sitl plan --fence-pond` (the Round Pond's outline and
    20 m of shore as the inclusion polygon) and the built-in mission uploaded to `slung-sitl run` over
    UDP, FENCE_ENABLE 1: take-off, the dip (the canister in the water), the fill and the return stay
    inside it with the canister's reach; no breach, sampled, home."""
    from slung_sitl.demo import fly_mission
    (tmp_path / "m.yaml").write_text(builtin_mission_yaml())
    assert cli_main(["plan", str(tmp_path / "m.yaml"), "-q", "--fence-pond", "-o", str(tmp_path / "m.plan")]) == 0
    mf = read_mission_file(tmp_path / "m.plan")
    assert [z.describe() for z in mf.fence.zones] == ["inclusion polygon (items 0-47)"]
    res = fly_mission(mf.items, out_dir=tmp_path / "out", quiet=True, timeout=240, params={"FENCE_ENABLE": 1},
                      fence=mf.fence.items())
    texts = " | ".join(res["texts"])
    assert res["ok"], res["texts"][-10:]
    assert "Fence received" in texts and "breached" not in texts, texts
    assert res["phases"][:5] == ["approach", "settle", "dip", "fill", "ascend"]
