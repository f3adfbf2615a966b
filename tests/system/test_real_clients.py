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
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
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


@pytest.fixture
def vehicle_link(tmp_path):
    """start(speedup) -> (vehicle, runner, port): the real vehicle behind the bridge, UDP to ``port``."""
    made = []

    def start(speedup="max"):
        v = build_vehicle(seed=0, state_dir=tmp_path / f"state{len(made)}")
        port = free_port()
        r = Runner(v, speedup=speedup, outs=[("127.0.0.1", port)])
        made.append(r)
        r.start()
        return v, r, port

    yield start
    for r in made:
        r.close()
        assert r.error is None, r.error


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
    # read back as ArduPilot answers: the *_INT frames as their plain twins (GLOBAL_INT 5 -> GLOBAL 0)
    plain = {L.MAV_FRAME_GLOBAL_INT: L.MAV_FRAME_GLOBAL, L.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: L.MAV_FRAME_GLOBAL_RELATIVE_ALT}
    assert json.loads(_line(out, "DOWNLOADED")) == [[i[0], plain.get(i[1], i[1]), *i[2:]] for i in imported]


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
