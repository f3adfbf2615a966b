"""One mission, every client, identical on board: clients nobody here wrote against the real vehicle
(in this process, behind the real bridge and UDP, flying at --speedup max in sim time).

* MAVSDK-Python (``mavsdk_grpc``, its bundled ``mavsdk_server``): connect, health ok, all parameters,
  take-off and land, ``mission_raw`` import of the project's ``.plan``, upload, start, the SAMPLE done;
* dronekit (``dronekit2``): ``connect(wait_ready=True)``, ``is_armable`` within 2 s, version known,
  rangefinder, ``simple_goto``;
* MAVProxy 1.8.75: ``wp load`` of the ``.waypoints``;
* pymavlink with QGroundControl's encoding of the ``.plan`` (PlanManager: params 5/6 x 1e7 unless the
  frame is MAV_FRAME_MISSION) and with the project's ground client.

Every upload must leave the vehicle storing the same items: the ones ``slung-sitl plan`` wrote.
"""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import third_party
from vehicle_links import vehicle_link  # noqa: F401  (the fixture)
from pymavlink import mavutil

from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from mission.builtin import builtin_mission_items, builtin_mission_yaml
from mission.items import Cmd
from slung_sitl.cli import main as cli_main
from slung_sitl.testing import GroundClient, free_port
from slung_sitl.testing.mavproxy import MavproxyConsole

L = mavutil.mavlink
CLIENTS = Path(__file__).parent / "clients"


def stored(items) -> list[tuple]:
    """What must be identical on board, whoever uploaded: everything but the ``current`` flag (each GCS
    marks another item; ArduPilot ignores it), params and altitude as the float32 they travel as, the
    position as its degE7."""
    f32 = np.float32
    return [(int(i.seq), int(i.command), int(i.frame), *(f32(v) for v in (i.param1, i.param2, i.param3, i.param4)),
             int(round(i.x * 1e7)), int(round(i.y * 1e7)), f32(i.z), bool(i.autocontinue), int(i.mission_type))
            for i in items]


EXPECTED = stored(builtin_mission_items())


@pytest.fixture(scope="module")
def plan_files(tmp_path_factory):
    """The example YAML through `slung-sitl plan` into a .plan and a .waypoints."""
    d = tmp_path_factory.mktemp("plan")
    (d / "m.yaml").write_text(builtin_mission_yaml())
    assert cli_main(["plan", str(d / "m.yaml"), "-q", "-o", str(d / "m.plan"), "-o", str(d / "m.waypoints")]) == 0
    return d / "m.plan", d / "m.waypoints"


def _run_client(args, timeout):
    p = subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def _line(out, tag):
    return next((line[len(tag) + 1:] for line in out.splitlines() if line.startswith(tag + " ")), None)


def test_mavsdk_grpc_imports_the_plan_flies_it_and_samples(vehicle_link, plan_files):
    pytest.importorskip("mavsdk_grpc")
    plan, _ = plan_files
    v, r, port = vehicle_link("max")
    s = __import__("socket").socket()
    s.bind(("127.0.0.1", 0))
    grpc_port = s.getsockname()[1]
    s.close()
    code, out, err = _run_client([CLIENTS / "mavsdk_grpc_client.py", port, grpc_port, plan], timeout=420)
    assert code == 0 and "DONE" in out, out + err[-3000:]
    assert int(_line(out, "PARAMS")) == len(v.params)                       # all parameters
    # MAVSDK's import of the .plan gives the vehicle exactly what the plan holds
    imported = json.loads(_line(out, "IMPORTED"))
    sample = [i for i in imported if i[2] == Cmd.SAMPLE][0]
    assert sample[1] == L.MAV_FRAME_MISSION and sample[3:5] == [0, 0]
    assert stored(v.get_mission()) == EXPECTED
    assert [res.outcome for res in v.executor.samples] == ["filled"]
    texts = json.loads(_line(out, "TEXTS"))
    assert any(t.startswith("SAMPLE 4: done") for t in texts), texts
    # read back as ArduPilot answers: the *_INT frames as their plain twins (GLOBAL_INT 5 -> GLOBAL 0),
    # item 0 the home in force (not the plan's planned home)
    plain = {L.MAV_FRAME_GLOBAL_INT: L.MAV_FRAME_GLOBAL, L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: L.MAV_FRAME_GLOBAL_RELATIVE_ALT}
    down = json.loads(_line(out, "DOWNLOADED"))
    assert down[1:] == [[i[0], plain.get(i[1], i[1]), *i[2:]] for i in imported][1:]
    lat, lon, alt = v.origin.to_geodetic(*v.home)
    assert down[0][:3] == [0, L.MAV_FRAME_GLOBAL, 16] and abs(down[0][-1] - alt) < 0.01
    assert (down[0][-3], down[0][-2]) == (round(lat * 1e7), round(lon * 1e7))


def test_dronekit_becomes_ready_and_flies_simple_goto(vehicle_link):
    pytest.importorskip("dronekit")
    v, r, port = vehicle_link(4.0)
    code, out, err = _run_client([CLIENTS / "dronekit_client.py", port], timeout=240)
    assert code == 0 and "DONE" in out, out + err[-3000:]
    assert _line(out, "OK is_armable") is not None and _line(out, "OK ekf_ok") is not None
    major, minor, patch, *_ = _line(out, "VERSION").split()
    assert (major, minor, patch) == ("4", "5", "7")
    assert float(_line(out, "RANGE")) >= 0.0


def _qgc_upload(m, plan_path) -> int:
    """Upload a .plan as QGroundControl does: home from plannedHomePosition at seq 0, each SimpleItem's
    params 5/6 x 1e7 into MISSION_ITEM_INT unless its frame is MAV_FRAME_MISSION (QGC PlanManager)."""
    doc = json.loads(Path(plan_path).read_text())["mission"]
    home = doc["plannedHomePosition"]
    rows = [dict(frame=0, command=16, params=[0, 0, 0, 0, *home], autoContinue=True)] + doc["items"]

    def enc(v, scale):
        return int(v * 1e7) if scale else int(v)
    m.mav.mission_count_send(1, 1, len(rows), 0)
    while True:
        msg = m.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=10)
        if msg is None or msg.get_type() == "MISSION_ACK":
            return None if msg is None else msg.type
        it = rows[msg.seq]
        p = [float("nan") if x is None else float(x) for x in it["params"]]
        scale = it["frame"] != L.MAV_FRAME_MISSION
        m.mav.mission_item_int_send(1, 1, msg.seq, it["frame"], it["command"], int(msg.seq == 0),
                                    int(it["autoContinue"]), *p[:4], enc(p[4], scale), enc(p[5], scale), p[6], 0)


def test_qgc_encoding_pymavlink_and_mavproxy_store_the_same_items(vehicle_link, plan_files, tmp_path):
    plan, wpl = plan_files
    v, r, port = vehicle_link(1.0)
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        assert m.wait_heartbeat(timeout=20)
        assert _qgc_upload(m, plan) == L.MAV_MISSION_ACCEPTED
        assert stored(v.get_mission()) == EXPECTED
    finally:
        m.close()
    v.set_mission([])
    c = GroundClient(f"udpin:127.0.0.1:{port}")
    try:
        c.wait_heartbeat(20)
        from mission.formats import read_mission_file
        assert c.upload_mission(read_mission_file(wpl).items) == L.MAV_MISSION_ACCEPTED
        assert stored(v.get_mission()) == EXPECTED
    finally:
        c.close()
    v.set_mission([])
    assert v.get_mission() == []
    # MAVProxy's `wp load` of the .waypoints
    mp = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path, args=("--source-system=255", "--cmd=set heartbeat 1"))
    try:
        mp.expect("Received", 60)
        mp.send(f"wp load {wpl}")
        mp.expect("Sent all", 30)
        t0 = time.monotonic()
        while len(v.get_mission()) != len(EXPECTED) and time.monotonic() - t0 < 10:
            time.sleep(0.1)
        assert stored(v.get_mission()) == EXPECTED
    finally:
        mp.close()


# ------------------------------------------------------------------ the mission protocol, client by client
def test_mavproxy_wp_list_on_an_empty_mission_shows_home(vehicle_link, tmp_path):
    """ArduPilot's item 0 is the home in force, so `wp list` of a vehicle without a mission lists one
    item: home, in the global frame (before: "Requesting 0 waypoints" and nothing)."""
    v, r, port = vehicle_link(1.0)
    lat, lon, alt = v.origin.to_geodetic(*v.home)
    mp = MavproxyConsole(f"udpin:127.0.0.1:{port}", tmp_path, args=("--source-system=255", "--cmd=set heartbeat 1"))
    try:
        mp.expect("Received", 60)
        mp.send("wp list")
        mp.expect("Requesting 1 waypoints", 20)
        line = mp.expect("16 0 ", 20).split()      # command 16, frame 0 (GLOBAL), lat, lon, alt AMSL
        assert abs(float(line[2]) - lat) < 1e-6 and abs(float(line[3]) - lon) < 1e-6 and abs(float(line[4]) - alt) < 0.01
        mp.expect("Saved 1 waypoints", 20)
    finally:
        mp.close()


def test_mavctl_uploads_and_downloads_a_mission(vehicle_link, tmp_path):
    """mavctl's `mission download` checks ArduPilot's convention strictly: seq 0 must be the home slot
    (NAV_WAYPOINT, GLOBAL, params 0, at HOME_POSITION within 1e-7 deg and 1 cm); before it exited 6
    because seq 0 came back as the uploaded placeholder."""
    import shutil
    mavctl = shutil.which("mavctl") or str(Path(sys.executable).parent / "mavctl")
    if not Path(mavctl).exists():
        pytest.skip("mavctl is not installed (pip install mavctl)")
    v, r, port = vehicle_link(1.0)
    lat, lon, _ = v.origin.to_geodetic(30.0, 40.0, 0.0)
    plan = {"version": 1, "items": [{"type": "takeoff", "altitude_m": 5.0},
                                    {"type": "waypoint", "lat_deg": round(lat, 7), "lon_deg": round(lon, 7),
                                     "altitude_m": 8.0, "hold_s": 0.0, "accept_radius_m": 0.0},
                                    {"type": "rtl"}]}
    (tmp_path / "m.json").write_text(json.dumps(plan))
    env = dict(__import__("os").environ, MAVCTL_HOME=str(tmp_path / "mavctl"))

    def run(*args, timeout=90):
        p = subprocess.run([mavctl, *args], capture_output=True, text=True, timeout=timeout, env=env)
        return p.returncode, p.stdout, p.stderr
    code, out, err = run("daemon", "start", "--connect", f"udpin:127.0.0.1:{port}")
    assert code == 0, out + err
    try:
        t0 = time.monotonic()
        while run("status")[0] != 0 and time.monotonic() - t0 < 30:
            time.sleep(0.5)
        code, out, err = run("mission", "download", "--json")
        assert code == 0 and json.loads(out)["items"] == [], out + err      # home alone: no items
        code, out, err = run("mission", "upload", str(tmp_path / "m.json"), "--confirm", "--json")
        assert code == 0 and json.loads(out)["accepted"], out + err
        assert [i.command for i in v.get_mission()] == [16, 22, 16, 20]
        code, out, err = run("mission", "download", "--json")
        assert code == 0, out + err
        assert json.loads(out) == plan
    finally:
        run("daemon", "stop")


def test_a_stalled_upload_times_out_for_both_sides_and_another_gcs_waits_its_turn(vehicle_link):
    """pymavlink, two GCSs on their own ports: A starts an upload and goes silent; B's MISSION_COUNT is
    DENIED with the reason (before: each cancelled the other's, ~190 times in 15 s with two retrying
    clients); A is re-requested every second, then told MAV_MISSION_OPERATION_CANCELLED and "Mission
    upload timeout" 8 s after its last item; then B's upload goes through."""
    v, r, port = vehicle_link(1.0)
    a = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        assert a.wait_heartbeat(timeout=20)
        vehicle_addr = next(iter(a.clients))                   # the vehicle's socket (udpin learns it)
        lat, lon, alt = v.origin.to_geodetic(*v.home)
        items = [(16, 0, lat, lon, alt), (22, 3, 0, 0, 5.0)]
        a.mav.mission_count_send(1, 1, 2, 0)
        req = a.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT"], blocking=True, timeout=10)
        assert req is not None and req.get_type() == "MISSION_REQUEST" and req.seq == 0
        cmd, frame, x, y, z = items[0]
        a.mav.mission_item_int_send(1, 1, 0, frame, cmd, 0, 1, 0, 0, 0, 0, int(x * 1e7), int(y * 1e7), z, 0)
        t_item = time.monotonic()
        # B: another GCS on its own socket, talking to the vehicle's socket
        bs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        bs.bind(("127.0.0.1", 0))
        benc = mavutil.mavlink.MAVLink(None, 254, 190)
        parser = mavutil.mavlink.MAVLink(None)

        def b_send(msg):
            bs.sendto(msg.pack(benc), vehicle_addr)

        def b_wait(types, timeout=10.0):
            bs.settimeout(0.5)
            t0 = time.monotonic()
            got = []
            while time.monotonic() - t0 < timeout:
                try:
                    data = bs.recv(65536)
                except OSError:
                    continue
                for m in parser.parse_buffer(data) or []:
                    got.append(m)
                    if m.get_type() in types:
                        return m, got
            return None, got
        b_send(benc.mission_count_encode(1, 1, 2, 0))
        ack, got = b_wait({"MISSION_ACK"})
        assert ack is not None and ack.type == L.MAV_MISSION_DENIED
        assert "an upload from system 255/190 is in progress" in "".join(m.text for m in got if m.get_type() == "STATUSTEXT")
        rerequests, texts, ack = 0, [], None
        while ack is None and time.monotonic() - t_item < 20:
            m = a.recv_match(type=["MISSION_REQUEST", "MISSION_ACK", "STATUSTEXT"], blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "MISSION_REQUEST":
                rerequests += 1
            elif m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            else:
                ack = m
        waited = time.monotonic() - t_item
        assert ack is not None and ack.type == L.MAV_MISSION_OPERATION_CANCELLED
        assert 7.5 < waited < 15 and rerequests >= 5, (waited, rerequests)
        assert any(t.startswith("Mission upload timeout") for t in texts), texts
        # now B's upload goes through
        b_send(benc.mission_count_encode(1, 1, 2, 0))
        for seq in range(2):
            req, _ = b_wait({"MISSION_REQUEST"})
            assert req is not None and req.seq == seq
            cmd, frame, x, y, z = items[seq]
            b_send(benc.mission_item_encode(1, 1, seq, frame, cmd, 0, 1, 0, 0, 0, 0, x, y, z, 0))
        ack, _ = b_wait({"MISSION_ACK"})
        assert ack is not None and ack.type == L.MAV_MISSION_ACCEPTED
        assert [i.command for i in v.get_mission()] == [16, 22]
        bs.close()
    finally:
        a.close()


def test_dronekit_downloads_an_empty_mission_uploads_and_reads_it_back(vehicle_link):
    """dronekit's `commands` API (what its mission_basic and mission_import_export examples use): the
    download of an empty mission completes with home (before: INVALID_SEQUENCE for item 0, a hang);
    the upload answers MISSION_REQUEST only (before: the vehicle sent MISSION_REQUEST_INT and the upload
    waited forever); MISSION_SET_CURRENT 0 is item 1."""
    pytest.importorskip("dronekit")
    v, r, port = vehicle_link(4.0)
    code, out, err = _run_client([CLIENTS / "dronekit_mission_client.py", port], timeout=240)
    assert code == 0 and "DONE" in out, out + err[-3000:]
    assert json.loads(_line(out, "EMPTY")) == []
    lat, lon, alt = (float(x) for x in _line(out, "HOME").split())
    hlat, hlon, halt = v.origin.to_geodetic(*v.home)
    assert abs(lat - hlat) < 1e-5 and abs(lon - hlon) < 1e-5 and abs(alt - halt) < 0.01
    down = json.loads(_line(out, "DOWNLOADED"))
    assert [d[:2] for d in down] == [[22, 3], [16, 3], [16, 3]] and [d[4] for d in down] == [10, 11, 12]
    assert [i.command for i in v.get_mission()] == [16, 22, 16, 16]


# dronekit-python's own examples, unchanged (found by third_party.examples, or skipped)
@pytest.mark.parametrize("example, speedup, home", [
    ("mission_basic", 10.0, None),                      # its waits are 1 s wall polls of a 100 m square's legs
    ("mission_import_export", 10.0, (-35.363261, 149.165230, 584.0, 353.0)),   # its file is at CMAC
])
def test_dronekit_examples_run_unchanged(example, speedup, home, tmp_path):
    pytest.importorskip("dronekit")
    src = third_party.examples("dronekit")
    import shutil
    work = tmp_path / example
    shutil.copytree(src / example, work)                 # mission_import_export writes next to itself
    v = build_vehicle(seed=0, home=home, state_dir=tmp_path / "state")
    port = free_port()
    r = Runner(v, speedup=speedup, outs=[("127.0.0.1", port)])
    r.start()
    try:
        p = subprocess.run([sys.executable, f"{example}.py", "--connect", f"udpin:127.0.0.1:{port}"], cwd=work,
                           capture_output=True, text=True, timeout=400)
    finally:
        r.close()
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    if example == "mission_basic":
        assert "Exit 'standard' mission when start heading to final waypoint (5)" in p.stdout
        assert [i.command for i in v.get_mission()] == [22, 16, 16, 16, 16, 16]
    else:
        mine = (work / "mpmission.txt").read_text().splitlines()[2:]
        back = (work / "exportedmission.txt").read_text().splitlines()[2:]
        assert len(back) == len(mine) == 6
        for a, b in zip(mine, back):                      # the same items, float32 apart
            fa, fb = a.split("\t"), b.split("\t")
            assert fa[2:4] == fb[2:4] and all(abs(float(x) - float(y)) < 1e-4 for x, y in zip(fa[8:11], fb[8:11]))
