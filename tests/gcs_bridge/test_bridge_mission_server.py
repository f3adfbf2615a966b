"""Mission protocol state machine, sans-IO, wall-clock timeouts fired by hand; through the router,
then the service alone."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import as_received, drained
from gcs_bridge.mission_server import MissionServer
from mission.items import Cmd
from mission.status import Event


def _items(gcs, vehicle, n=4):
    lat0, lon0 = vehicle.origin.lat0, vehicle.origin.lon0
    out = []
    for i in range(n):
        cmd = Cmd.NAV_TAKEOFF if i == 1 else Cmd.NAV_WAYPOINT
        out.append(dict(seq=i, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=int(cmd), current=0,
                        autocontinue=1, param1=0, param2=0, param3=0, param4=0,
                        x=round((lat0 + 1e-4 * i) * 1e7), y=round((lon0 + 2e-4 * i) * 1e7), z=10.0 + i))
    return out


def _upload(gcs, items, legacy=False, skip_first_request=False):
    gcs.send(gcs.mav.mission_count_encode(1, 1, len(items), 0))
    while True:
        req = gcs.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"))
        if req is None or req.get_type() == "MISSION_ACK":
            return req
        it = dict(items[req.seq])
        if legacy:
            it["x"], it["y"] = it["x"] * 1e-7, it["y"] * 1e-7
            gcs.send(gcs.mav.mission_item_encode(1, 1, **it))
        else:
            gcs.send(gcs.mav.mission_item_int_encode(1, 1, **it))


def test_upload_download_roundtrip_int(gcs, vehicle):
    items = _items(gcs, vehicle)
    ack = _upload(gcs, items)
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    assert len(vehicle.mission) == 4 and vehicle.mission[1].command == Cmd.NAV_TAKEOFF
    assert vehicle.mission[2].frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT  # *_INT stored as plain
    assert abs(vehicle.mission[2].x - (vehicle.origin.lat0 + 2e-4)) < 1e-7
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, 0))
    cnt = gcs.wait_type("MISSION_COUNT")
    assert cnt.count == 4
    for i in range(4):
        gcs.send(gcs.mav.mission_request_int_encode(1, 1, i, 0))
        it = gcs.wait_type("MISSION_ITEM_INT", seq=i)
        assert it.x == items[i]["x"] and it.y == items[i]["y"] and it.z == items[i]["z"]
    gcs.send(gcs.mav.mission_request_int_encode(1, 1, 9, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_INVALID_SEQUENCE


def test_upload_legacy_mission_item(gcs, vehicle):
    items = _items(gcs, vehicle, 3)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    assert gcs.wait_type("MISSION_REQUEST_INT", seq=0)
    it = dict(items[0])
    it["x"], it["y"] = it["x"] * 1e-7, it["y"] * 1e-7
    gcs.send(gcs.mav.mission_item_encode(1, 1, **it))
    assert gcs.wait_type("MISSION_REQUEST", seq=1)  # switched to the legacy request
    ack = _upload(gcs, items, legacy=True)
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_request_encode(1, 1, 2, 0))
    it = gcs.wait_type("MISSION_ITEM", seq=2)
    assert abs(it.x - items[2]["x"] * 1e-7) < 1e-5


def test_refused_upload_leaves_mission_unchanged(gcs, vehicle):
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    before = list(vehicle.mission)
    bad = _items(gcs, vehicle)
    bad[1]["z"] = -5.0  # takeoff below home: the vehicle says invalid_param7
    ack = _upload(gcs, bad)
    assert ack.type == mav.MAV_MISSION_INVALID_PARAM7
    assert vehicle.mission == before
    bad = _items(gcs, vehicle)
    bad[2]["command"] = 4242
    assert _upload(gcs, bad).type == mav.MAV_MISSION_UNSUPPORTED
    bad = _items(gcs, vehicle)
    bad[2]["x"] = 950000000  # latitude 95 deg
    assert _upload(gcs, bad).type == mav.MAV_MISSION_INVALID_PARAM5_X
    assert vehicle.mission == before


def test_out_of_order_items_rerequested(gcs, vehicle):
    items = _items(gcs, vehicle)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 4, 0))
    assert gcs.wait_type("MISSION_REQUEST_INT", seq=0)
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, **items[2]))
    assert gcs.wait_type("MISSION_REQUEST_INT", seq=0)
    ack = _upload(gcs, items)
    assert ack.type == mav.MAV_MISSION_ACCEPTED


def test_timeout_retries_then_cancel(gcs, vehicle):
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    reqs = 0
    ack = None
    for _ in range(600):  # 12 s wall
        for m in gcs.step(0.02, advance_sim=False):
            if m.get_type() == "MISSION_REQUEST_INT":
                reqs += 1
            if m.get_type() == "MISSION_ACK":
                ack = m
        if ack:
            break
    assert reqs == 6 and ack.type == mav.MAV_MISSION_OPERATION_CANCELLED
    assert vehicle.mission == []


def test_absurd_count_clear_and_types(gcs, vehicle):
    gcs.send(gcs.mav.mission_count_encode(1, 1, 60000, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_NO_SPACE
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_count_encode(1, 1, 0, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED and vehicle.mission == []
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED and vehicle.mission == []
    for mtype in (mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY):
        gcs.send(gcs.mav.mission_count_encode(1, 1, 2, mtype))
        ack = gcs.wait_type("MISSION_ACK")
        assert ack.type == mav.MAV_MISSION_UNSUPPORTED and ack.mission_type == mtype
        gcs.send(gcs.mav.mission_request_list_encode(1, 1, mtype))
        cnt = gcs.wait_type("MISSION_COUNT")
        assert cnt.count == 0 and cnt.mission_type == mtype


def test_set_current_and_progress_events(gcs, vehicle):
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_set_current_encode(1, 1, 2))
    mc = gcs.wait_type("MISSION_CURRENT", seq=2)
    assert mc is not None and mc.total == 3
    vehicle.events.append(Event("item_reached", seq=2))
    assert gcs.wait_type("MISSION_ITEM_REACHED", seq=2) is not None
    vehicle.events.append(Event("statustext", "Sampling started", 5))
    st = gcs.wait_type("STATUSTEXT", text="Sampling started")
    assert st.severity == 5


def _sample_items(vehicle, x=0, y=0, frame=mav.MAV_FRAME_MISSION):
    """Home, take-off, the sample point's waypoint, the SAMPLE (params 5/6 ``x``/``y`` as sent)."""
    items = _items(None, vehicle, 3)
    items.append(dict(seq=3, frame=frame, command=int(Cmd.SAMPLE), current=0,
                      autocontinue=1, param1=250, param2=0.05, param3=120, param4=1, x=x, y=y, z=0.0))
    return items


def test_sample_without_a_position_is_stored_as_sent(gcs, vehicle):
    """The SAMPLE is a MISSION-frame item with x = y = 0 (every GCS sends those unchanged); it goes up
    and comes back as it is, in MISSION_ITEM_INT and legacy MISSION_ITEM alike."""
    assert _upload(gcs, _sample_items(vehicle)).type == mav.MAV_MISSION_ACCEPTED
    s = vehicle.mission[3]
    assert (s.command, s.frame, s.x, s.y, s.param1) == (Cmd.SAMPLE, mav.MAV_FRAME_MISSION, 0.0, 0.0, 250)
    assert _upload(gcs, _sample_items(vehicle), legacy=True).type == mav.MAV_MISSION_ACCEPTED
    assert vehicle.mission[3] == s
    gcs.send(gcs.mav.mission_request_int_encode(1, 1, 3, 0))
    it = gcs.wait_type("MISSION_ITEM_INT", seq=3)
    assert (it.command, it.frame, it.x, it.y) == (Cmd.SAMPLE, mav.MAV_FRAME_MISSION, 0, 0)


def test_refused_item_names_item_field_value_and_why(gcs, vehicle):
    """A bad item stops the upload with the precise MAV_MISSION_RESULT and a STATUSTEXT naming the
    item, the field, the value and why; nothing is stored."""
    before = list(vehicle.mission)
    items = _items(None, vehicle, 3)
    items[2]["x"] = -950000000                          # -95 degrees
    n = len(gcs.received)
    ack = _upload(gcs, items)
    assert ack.type == mav.MAV_MISSION_INVALID_PARAM5_X and vehicle.mission == before
    text = "".join(m.text for m in gcs.received[n:] if m.get_type() == "STATUSTEXT")
    assert text == "Mission refused: item 2 (NAV_WAYPOINT) x: latitude -95 is outside [-90, 90]"
    items = _items(None, vehicle, 3)
    items[2]["frame"] = 33
    assert _upload(gcs, items).type == mav.MAV_MISSION_UNSUPPORTED_FRAME and vehicle.mission == before


def test_home_with_unknown_altitude_accepted(gcs, vehicle):
    """Item 0 (home) is never flown: a NaN altitude (a PX4 plan's null) is no reason to refuse."""
    items = _items(None, vehicle, 3)
    items[0]["z"] = float("nan")
    assert _upload(gcs, items).type == mav.MAV_MISSION_ACCEPTED
    items[2]["z"] = float("nan")
    assert _upload(gcs, items).type == mav.MAV_MISSION_INVALID_PARAM7


# ------------------------------------------------------------------------------ the service alone
def test_one_upload_at_a_time_and_other_peers_cannot_disturb_it(vehicle, outbox, gcs_enc):
    server = MissionServer(vehicle, outbox, retry_s=1.5, max_retries=2)
    items = _items(None, vehicle, 2)
    server.on_count(as_received(gcs_enc.mission_count_encode(1, 1, 2, 0)), "a", 0.0, 0.0)
    server.on_item(as_received(gcs_enc.mission_item_int_encode(1, 1, **items[0]), 254), "b", 0.1, 0.0)
    server.on_item(as_received(gcs_enc.mission_item_int_encode(1, 1, **items[0])), "a", 0.2, 0.0)
    server.poll(1.6, 0.0)                            # 1.4 s since the last request: not yet
    server.poll(1.8, 0.0)                            # re-request seq 1
    server.on_item(as_received(gcs_enc.mission_item_int_encode(1, 1, **items[1])), "a", 1.9, 0.0)
    got = drained(outbox)
    assert [(p, m.get_type(), getattr(m, "seq", None)) for p, m in got] == [
        ("a", "MISSION_REQUEST_INT", 0), ("a", "MISSION_REQUEST_INT", 1), ("a", "MISSION_REQUEST_INT", 1),
        ("a", "MISSION_ACK", None)]
    assert got[-1][1].type == mav.MAV_MISSION_ACCEPTED and len(vehicle.mission) == 2
    server.on_count(as_received(gcs_enc.mission_count_encode(1, 1, 2, 0)), "a", 10.0, 0.0)
    for wall in (11.6, 13.2, 14.8):
        server.poll(wall, 0.0)
    got = [m.get_type() for _, m in drained(outbox)]
    assert got == ["MISSION_REQUEST_INT"] * 3 + ["MISSION_ACK", "STATUSTEXT"]   # 2 retries, then cancelled
    assert len(vehicle.mission) == 2                 # the stored mission is untouched
