"""Fence and rally points over the mission protocol, the real vehicle behind the sans-IO core (in memory):

* QGroundControl's encoding replayed from its source: a plan's ``geoFence`` as GeoFenceController /
  GeoFenceManager::sendToVehicle turn it into items (polygon vertices with their count in param1, then
  circles with their radius, then the breach return point; MAV_FRAME_GLOBAL, autocontinue 0), its
  ``rallyPoints`` as RallyPointManager::sendToVehicle (NAV_RALLY_POINT, GLOBAL_RELATIVE_ALT), each item
  written by PlanManager::_handleMissionRequest (MISSION_ITEM_INT, x/y = degrees x 1e7 as C truncates,
  current = seq 0) - for a plan that `slung-sitl plan` wrote;
* the capability bits QGC's GeoFenceManager / RallyPointManager::supported() read;
* bad input: MAV_MISSION_RESULT and a STATUSTEXT naming the item and why, the stored fence unchanged;
* MISSION_CLEAR_ALL of MAV_MISSION_TYPE_ALL, DO_FENCE_ENABLE, FENCE_STATUS and SYS_STATUS's bits at a
  breach, the fence and rally points kept in the state dir across a restart.
"""
from __future__ import annotations

import json

import pytest
from conftest import MemGcs
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge.core import MavlinkCore
from mission.builtin import builtin_mission_yaml
from slung_sitl.cli import main as cli_main

FENCE, RALLY, ALL = mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY, mav.MAV_MISSION_TYPE_ALL


@pytest.fixture
def veh(tmp_path):
    v = build_vehicle(seed=0, state_dir=tmp_path / "state")
    v.advance(1.0)
    return v


@pytest.fixture
def gcs(veh):
    return MemGcs(MavlinkCore(veh, sysid=1), veh)


def ll(v, e, n):
    return v.origin.to_geodetic(e, n, 0.0)[:2]


def qgc_fence_rows(geo_fence: dict) -> list[tuple]:
    """GeoFenceManager::sendToVehicle over a plan's geoFence: (command, frame, param1, lat, lon, alt)."""
    rows = []
    for poly in geo_fence["polygons"]:
        cmd = mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if poly["inclusion"] else \
            mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        rows += [(cmd, mav.MAV_FRAME_GLOBAL, len(poly["polygon"]), la, lo, 0.0) for la, lo in poly["polygon"]]
    for c in geo_fence["circles"]:
        cmd = mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if c["inclusion"] else mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        rows.append((cmd, mav.MAV_FRAME_GLOBAL, c["circle"]["radius"], *c["circle"]["center"], 0.0))
    if "breachReturn" in geo_fence:
        rows.append((mav.MAV_CMD_NAV_FENCE_RETURN_POINT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, 0.0, *geo_fence["breachReturn"]))
    return rows


def qgc_rally_rows(rally_points: dict) -> list[tuple]:
    """RallyPointManager::sendToVehicle over a plan's rallyPoints."""
    return [(mav.MAV_CMD_NAV_RALLY_POINT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, 0.0, la, lo, alt)
            for la, lo, alt in rally_points["points"]]


def upload(gcs, rows, mtype):
    """PlanManager's write: MISSION_COUNT, then each MISSION_REQUEST(_INT) answered with a MISSION_ITEM_INT
    (x/y = degrees x 1e7 truncated as the C conversion does, current = seq 0); the final MISSION_ACK."""
    gcs.send(gcs.mav.mission_count_encode(1, 1, len(rows), mtype))
    while True:
        m = gcs.wait(lambda m: m.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK")
                     and m.mission_type == mtype)
        if m is None or m.get_type() == "MISSION_ACK":
            return m
        cmd, frame, p1, la, lo, alt = rows[m.seq]
        gcs.send(gcs.mav.mission_item_int_encode(1, 1, m.seq, frame, cmd, int(m.seq == 0), 0, float(p1), 0, 0, 0,
                                                 int(la * 1e7), int(lo * 1e7), float(alt), mtype))


def download(gcs, mtype):
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, mtype))
    n = gcs.wait_type("MISSION_COUNT", mission_type=mtype).count
    out = []
    for seq in range(n):
        gcs.send(gcs.mav.mission_request_int_encode(1, 1, seq, mtype))
        out.append(gcs.wait_type("MISSION_ITEM_INT", seq=seq, mission_type=mtype))
    gcs.send(gcs.mav.mission_ack_encode(1, 1, mav.MAV_MISSION_ACCEPTED, mtype))
    return out


def texts(gcs, since):
    return gcs.texts(since)          # (the 50-byte chunks of each STATUSTEXT joined)


@pytest.fixture
def plan_doc(tmp_path, veh):
    """A .plan `slung-sitl plan` wrote: the built-in mission, the pond fence, an exclusion circle over the
    pond and two rally points."""
    import yaml
    d = yaml.safe_load(builtin_mission_yaml())
    d["fence"] = {"pond": 20, "exclude": [{"east_m": -120, "north_m": 0, "radius_m": 10}]}
    d["rally"] = [{"east_m": 10, "north_m": 12, "alt_m": 12}, {"east_m": -5, "north_m": -20, "alt_m": 9}]
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(d))
    assert cli_main(["plan", str(tmp_path / "m.yaml"), "-q", "-o", str(tmp_path / "m.plan")]) == 0
    return json.loads((tmp_path / "m.plan").read_text())


def test_qgc_uploads_a_plans_fence_and_rally_points_and_reads_them_back(gcs, veh, plan_doc):
    fence_rows, rally_rows = qgc_fence_rows(plan_doc["geoFence"]), qgc_rally_rows(plan_doc["rallyPoints"])
    assert len(fence_rows) == 49 and len(rally_rows) == 2
    n = len(gcs.received)
    ack = upload(gcs, fence_rows, FENCE)
    assert ack.type == mav.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
    assert "Fence received" in texts(gcs, n)
    ack = upload(gcs, rally_rows, RALLY)
    assert ack.type == mav.MAV_MISSION_ACCEPTED and "Rally points received" in texts(gcs, n)
    # on board: what QGC sent (degE7 as it truncated them), and the zones the vehicle checks
    stored = veh.get_fence()
    assert [(i.command, i.frame, i.param1, round(i.x * 1e7), round(i.y * 1e7)) for i in stored] == \
        [(c, f, p1, int(la * 1e7), int(lo * 1e7)) for c, f, p1, la, lo, _ in fence_rows]
    assert [z.describe() for z in veh.fence.fence.zones] == ["inclusion polygon (items 0-47)", "exclusion circle (item 48)"]
    assert [(p.alt_m, p.seq) for p in veh._rally] == [(12.0, 0), (9.0, 1)]
    # GeoFenceManager / RallyPointManager::_planManagerLoadComplete read them back as they were sent
    down = download(gcs, FENCE)
    assert [(m.command, m.param1, m.x, m.y) for m in down] == [(c, p1, int(la * 1e7), int(lo * 1e7))
                                                               for c, _, p1, la, lo, _ in fence_rows]
    down = download(gcs, RALLY)
    assert [(m.command, m.frame, m.z) for m in down] == [(5100, 3, 12.0), (5100, 3, 9.0)]


@pytest.mark.parametrize("spoil,result,text", [
    (lambda r: [r[0], r[1], (r[2][0], r[2][1], 2.0, *r[2][3:])] + r[3:], mav.MAV_MISSION_INVALID_PARAM1,
     "Fence refused: item 2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION) param1: vertex count 2: a polygon has 3 to 255 vertices"),
    (lambda r: r[:3], mav.MAV_MISSION_ERROR,
     "Fence refused: items 0-2 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): 3 vertices where param1 says 4 (the list ends)"),
    (lambda r: [r[0], r[2], r[1], r[3]], mav.MAV_MISSION_ERROR,
     "Fence refused: inclusion polygon (items 0-3): edge 0-1 crosses edge 2-3 (the polygon intersects itself)"),
    (lambda r: r + [(mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0, 0.0, *r[0][3:])], mav.MAV_MISSION_INVALID_PARAM1,
     "Fence refused: item 4 (NAV_FENCE_CIRCLE_EXCLUSION) param1: radius 0 m: a circle's radius must be > 0"),
    (lambda r: [(c, f, p, la + 0.01, lo, a) for c, f, p, la, lo, a in r], mav.MAV_MISSION_ERROR,
     "the vehicle would be in breach at home"),
    (lambda r: r + [(16, 0, 0.0, *r[0][3:])], mav.MAV_MISSION_UNSUPPORTED,
     "Fence refused: item 4 (NAV_WAYPOINT): not a fence item"),
])
def test_bad_fences_are_refused_naming_the_item_and_the_stored_fence_stays(gcs, veh, spoil, result, text):
    good = [(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0, 4.0, *ll(veh, e, n), 0.0)
            for e, n in ((-50, -50), (50, -50), (50, 50), (-50, 50))]
    assert upload(gcs, good, FENCE).type == mav.MAV_MISSION_ACCEPTED
    before = veh.get_fence()
    n = len(gcs.received)
    ack = upload(gcs, spoil(good), FENCE)
    assert ack.type == result and ack.mission_type == FENCE
    said = texts(gcs, n)
    assert any(text in t for t in said), said
    assert veh.get_fence() == before and len(download(gcs, FENCE)) == 4


def test_bad_rally_points_are_refused_and_the_stored_ones_stay(gcs, veh):
    assert upload(gcs, [(5100, 3, 0.0, *ll(veh, 20, 0), 10.0)], RALLY).type == mav.MAV_MISSION_ACCEPTED
    for rows, result, text in (
            ([(5100, 3, 0.0, *ll(veh, 500, 0), 10.0)], mav.MAV_MISSION_ERROR,
             "Rally refused: item 0 (NAV_RALLY_POINT): 500 m from home, beyond RALLY_LIMIT_KM 0.3 km"),
            ([(5100, 0, 0.0, *ll(veh, 20, 0), 10.0)], mav.MAV_MISSION_UNSUPPORTED_FRAME,
             "Rally refused: item 0 (NAV_RALLY_POINT) frame: 0: a rally point's altitude is above home"),
            ([(5001, 3, 3.0, *ll(veh, 20, 0), 10.0)], mav.MAV_MISSION_UNSUPPORTED,
             "Rally refused: item 0 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): not a rally point")):
        n = len(gcs.received)
        ack = upload(gcs, rows, RALLY)
        assert ack.type == result and any(text in t for t in texts(gcs, n)), texts(gcs, n)
    assert len(veh.get_rally()) == 1 and veh.get_rally()[0].z == 10.0


def test_clear_all_types_and_a_running_mission_refuses_the_lot(gcs, veh):
    o = veh.origin
    mission = [(16, 0, 0.0, o.lat0, o.lon0, o.alt0), (22, 3, 0.0, o.lat0, o.lon0, 5.0),
               (16, 3, 0.0, *ll(veh, 10, 0), 5.0)]
    assert upload(gcs, mission, mav.MAV_MISSION_TYPE_MISSION).type == mav.MAV_MISSION_ACCEPTED
    assert upload(gcs, [(5003, 0, 80.0, o.lat0, o.lon0, 0.0)], FENCE).type == mav.MAV_MISSION_ACCEPTED
    assert upload(gcs, [(5100, 3, 0.0, *ll(veh, 20, 0), 10.0)], RALLY).type == mav.MAV_MISSION_ACCEPTED
    veh.set_mode(Mode.GUIDED)
    assert veh.arm().ok and veh.set_mode(Mode.AUTO).ok
    gcs.step(0.05, n=20)
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, ALL))
    ack = gcs.wait_type("MISSION_ACK", mission_type=ALL)
    assert ack.type == mav.MAV_MISSION_ERROR and len(veh.get_fence()) == 1 and len(veh.get_rally()) == 1
    veh.set_mode(Mode.LAND)
    gcs.step(0.1, n=20)
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, ALL))
    assert gcs.wait_type("MISSION_ACK", mission_type=ALL).type == mav.MAV_MISSION_ACCEPTED
    assert veh.get_fence() == [] and veh.get_rally() == [] and len(veh.get_mission()) <= 1
    for mtype in (FENCE, RALLY):
        assert download(gcs, mtype) == []


def test_do_fence_enable_fence_status_and_sys_status_at_a_breach(gcs, veh):
    o = veh.origin
    sq = [(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 0, 4.0, *ll(veh, e, n), 0.0)
          for e, n in ((10, -5), (20, -5), (20, 5), (10, 5))]
    assert upload(gcs, sq, FENCE).type == mav.MAV_MISSION_ACCEPTED
    sys = gcs.wait_type("SYS_STATUS", timeout=2.0)
    G = mav.MAV_SYS_STATUS_GEOFENCE
    assert sys.onboard_control_sensors_present & G and not sys.onboard_control_sensors_enabled & G
    assert gcs.command(mav.MAV_CMD_DO_FENCE_ENABLE, 1).result == mav.MAV_RESULT_ACCEPTED
    sys = gcs.wait(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_enabled & G, timeout=2.0)
    assert sys is not None and sys.onboard_control_sensors_health & G
    st = gcs.wait_type("FENCE_STATUS", timeout=3.0)
    assert (st.breach_status, st.breach_count) == (0, 0)
    veh.set_mode(Mode.GUIDED)
    assert veh.arm().ok and veh.takeoff(5.0).ok
    gcs.step(0.1, n=120)
    assert veh.set_position_target(PositionTarget(pos_enu=(30.0, 0.0, 5.0))).ok
    n = len(gcs.received)
    st = gcs.wait(lambda m: m.get_type() == "FENCE_STATUS" and m.breach_status == 1, timeout=30.0)
    assert st is not None and st.breach_type == mav.FENCE_BREACH_BOUNDARY and st.breach_count == 1
    assert "Polygon fence breached" in texts(gcs, n) and veh.mode == Mode.RTL      # FENCE_ACTION 1
    sys = gcs.wait_type("SYS_STATUS", timeout=2.0)
    assert not sys.onboard_control_sensors_health & G                               # MAVProxy: "fence breach"
    assert gcs.command(mav.MAV_CMD_DO_FENCE_ENABLE, 0).result == mav.MAV_RESULT_ACCEPTED
    gcs.step(0.1, n=10)
    assert veh.fence.active == 0 and "fence" not in veh.failsafes
    r = gcs.command(mav.MAV_CMD_DO_FENCE_ENABLE, 7)
    assert r.result == mav.MAV_RESULT_FAILED


def test_fence_and_rally_points_are_kept_in_the_state_dir(tmp_path, veh, gcs):
    o = veh.origin
    assert upload(gcs, [(5003, 0, 80.0, o.lat0, o.lon0, 0.0)], FENCE).type == mav.MAV_MISSION_ACCEPTED
    assert upload(gcs, [(5100, 3, 0.0, *ll(veh, 20, 0), 10.0)], RALLY).type == mav.MAV_MISSION_ACCEPTED
    assert (tmp_path / "state" / "fence.json").exists() and (tmp_path / "state" / "rally.json").exists()
    again = build_vehicle(seed=0, state_dir=tmp_path / "state")
    assert again.get_fence() == veh.get_fence() and again.get_rally() == veh.get_rally()
    assert again.fence.zones is not None and again.fence.fence.zones[0].radius_m == 80.0


def test_a_fence_that_cannot_be_saved_is_refused_over_the_link_and_the_previous_one_stays(tmp_path, veh, gcs,
                                                                                          monkeypatch):
    import errno

    import autopilot.sitl as sitl
    o = veh.origin
    assert upload(gcs, [(5003, 0, 80.0, o.lat0, o.lon0, 0.0)], FENCE).type == mav.MAV_MISSION_ACCEPTED
    first = veh.get_fence()

    def disk_full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(sitl, "atomic_write_text", disk_full)
    n = len(gcs.received)
    ack = upload(gcs, [(5003, 0, 60.0, o.lat0, o.lon0, 0.0)], FENCE)
    assert ack.type == mav.MAV_MISSION_ERROR
    assert any("Fence not saved, previous fence kept: fence.json: No space left" in t for t in texts(gcs, n))
    assert veh.get_fence() == first and "fence" in veh.storage_faults
    assert veh.fence.fence.zones[0].radius_m == 80.0                 # in force: what is on disk
    monkeypatch.undo()
    assert build_vehicle(seed=0, state_dir=tmp_path / "state").get_fence() == first


def test_a_stalled_fence_upload_is_cancelled_and_the_stored_fence_stays(gcs, veh):
    """The partial-failure rule of missions (ArduPilot's MissionItemProtocol, one per type): a fence upload
    whose GCS stops answering is cancelled 8 wall s after its last item with "Fence upload timeout"; the
    fence in force and on disk is the one before; a rally upload meanwhile is its own transfer."""
    o = veh.origin
    assert upload(gcs, [(5003, 0, 80.0, o.lat0, o.lon0, 0.0)], FENCE).type == mav.MAV_MISSION_ACCEPTED
    before = veh.get_fence()
    sq = [(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0, 4.0, *ll(veh, e, n), 0.0)
          for e, n in ((-50, -50), (50, -50), (50, 50), (-50, 50))]
    gcs.send(gcs.mav.mission_count_encode(1, 1, 4, FENCE))
    assert gcs.wait_type("MISSION_REQUEST", seq=0, mission_type=FENCE)
    cmd, frame, p1, la, lo, alt = sq[0]
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, 0, frame, cmd, 1, 0, p1, 0, 0, 0, int(la * 1e7), int(lo * 1e7),
                                             alt, FENCE))
    assert upload(gcs, [(5100, 3, 0.0, *ll(veh, 20, 0), 10.0)], RALLY).type == mav.MAV_MISSION_ACCEPTED
    n, ack = len(gcs.received), None
    for _ in range(600):                                  # 12 s of wall time, fired by hand
        ack = next((m for m in gcs.step(0.02, advance_sim=False)
                    if m.get_type() == "MISSION_ACK" and m.mission_type == FENCE), None)
        if ack:
            break
    assert ack is not None and ack.type == mav.MAV_MISSION_OPERATION_CANCELLED
    assert any("Fence upload timeout" in t for t in texts(gcs, n)), texts(gcs, n)
    assert veh.get_fence() == before and veh.fence.fence.zones[0].radius_m == 80.0
    assert len(veh.get_rally()) == 1
    assert upload(gcs, sq, FENCE).type == mav.MAV_MISSION_ACCEPTED and len(veh.get_fence()) == 4
