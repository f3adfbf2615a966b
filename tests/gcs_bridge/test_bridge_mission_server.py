"""Mission protocol state machine, sans-IO, wall-clock timeouts fired by hand; through the router,
then the service alone."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

import math

from conftest import MemGcs, as_received, drained
from gcs_bridge.mission_server import MissionServer
from mission.items import Cmd
from mission.status import Event, Result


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
        req = gcs.wait(lambda m: m.get_type() in ("MISSION_REQUEST", "MISSION_ACK"))
        if req is None or req.get_type() == "MISSION_ACK":
            return req
        it = dict(items[req.seq])
        if legacy:
            it["x"], it["y"] = it["x"] * 1e-7, it["y"] * 1e-7
            gcs.send(gcs.mav.mission_item_encode(1, 1, **it))
        else:
            gcs.send(gcs.mav.mission_item_int_encode(1, 1, **it))


def _texts(gcs, since=0) -> list[str]:
    """The STATUSTEXTs received since ``since``, chunked ones put together."""
    out, parts = [], {}
    for m in gcs.received[since:]:
        if m.get_type() != "STATUSTEXT":
            continue
        if m.id == 0:
            out.append(m.text)
        else:
            parts.setdefault(m.id, []).append(m.text)
    return out + ["".join(p) for p in parts.values()]


def _home(vehicle):
    return vehicle.origin.to_geodetic(*vehicle.home)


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
    for i in range(1, 4):
        gcs.send(gcs.mav.mission_request_int_encode(1, 1, i, 0))
        it = gcs.wait_type("MISSION_ITEM_INT", seq=i)
        assert it.x == items[i]["x"] and it.y == items[i]["y"] and it.z == items[i]["z"]
    gcs.send(gcs.mav.mission_request_int_encode(1, 1, 9, 0))
    assert gcs.wait_type("MISSION_COUNT").count == 4            # told the count again, as ArduPilot
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_INVALID_SEQUENCE


def test_the_vehicle_requests_with_mission_request_and_takes_either_item(gcs, vehicle):
    """ArduPilot requests every item with MISSION_REQUEST (dronekit's upload answers only that) and takes
    MISSION_ITEM_INT (QGC, MAVSDK) or MISSION_ITEM (dronekit) in reply, mixed even; the float one earns
    ArduPilot's warning once per upload; the ACK is followed by "Flight plan received"."""
    items = _items(gcs, vehicle, 4)
    n = len(gcs.received)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 4, 0))
    for seq in range(4):
        req = gcs.wait(lambda m: m.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"))
        assert (req.get_type(), req.seq) == ("MISSION_REQUEST", seq)
        it = dict(items[seq])
        if seq % 2:
            it["x"], it["y"] = it["x"] * 1e-7, it["y"] * 1e-7
            gcs.send(gcs.mav.mission_item_encode(1, 1, **it))
        else:
            gcs.send(gcs.mav.mission_item_int_encode(1, 1, **it))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert gcs.wait_type("STATUSTEXT", text="Flight plan received") is not None
    assert abs(vehicle.mission[3].x - items[3]["x"] * 1e-7) < 1e-5    # float32 degrees
    assert not [m for m in gcs.received[n:] if m.get_type() == "MISSION_REQUEST_INT"]
    assert _texts(gcs, n).count("got MISSION_ITEM; GCS should send MISSION_ITEM_INT") == 1
    # a download with the legacy request is answered with MISSION_ITEM
    gcs.send(gcs.mav.mission_request_encode(1, 1, 2, 0))
    it = gcs.wait_type("MISSION_ITEM", seq=2)
    assert abs(it.x - items[2]["x"] * 1e-7) < 1e-5


def test_item_0_is_always_the_current_home(gcs, vehicle):
    """An empty mission downloads as one item, home, in the global frame (dronekit's download asks for
    item 0 whatever the count; MAVProxy's `wp list` shows it); after an upload item 0 is still the home
    in force, not what was uploaded there; it follows DO_SET_HOME."""
    lat, lon, alt = _home(vehicle)
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, 0))
    assert gcs.wait_type("MISSION_COUNT").count == 1
    for request, reply in ((gcs.mav.mission_request_int_encode, "MISSION_ITEM_INT"),
                           (gcs.mav.mission_request_encode, "MISSION_ITEM")):
        gcs.send(request(1, 1, 0, 0))
        it = gcs.wait_type(reply, seq=0)
        scale, tol = (1e7, 2e-7) if reply == "MISSION_ITEM_INT" else (1.0, 5e-6)    # degE7 / float32 degrees
        assert (it.command, it.frame, it.current, it.autocontinue) == (16, mav.MAV_FRAME_GLOBAL, 0, 1)
        assert (it.param1, it.param2, it.param3, it.param4) == (0, 0, 0, 0)
        assert abs(it.x / scale - lat) < tol and abs(it.y / scale - lon) < tol and abs(it.z - alt) < 1e-3
    items = _items(gcs, vehicle, 3)
    items[0].update(command=int(Cmd.NAV_TAKEOFF), frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=0, y=0, z=10.0)
    assert _upload(gcs, items).type == mav.MAV_MISSION_ACCEPTED      # dronekit's placeholder at seq 0
    vehicle.home = (10.0, 20.0, 3.0)
    lat, lon, alt = _home(vehicle)
    gcs.send(gcs.mav.mission_request_int_encode(1, 1, 0, 0))
    it = gcs.wait_type("MISSION_ITEM_INT", seq=0)
    assert (it.command, it.frame) == (16, mav.MAV_FRAME_GLOBAL)
    assert abs(it.x * 1e-7 - lat) < 2e-7 and abs(it.y * 1e-7 - lon) < 2e-7 and abs(it.z - alt) < 1e-3


def test_refused_upload_leaves_mission_unchanged(gcs, vehicle):
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    before = list(vehicle.mission)
    bad = _items(gcs, vehicle)
    bad[1]["z"] = -5.0  # takeoff below home: the vehicle says invalid_param7
    n = len(gcs.received)
    ack = _upload(gcs, bad)
    assert ack.type == mav.MAV_MISSION_INVALID_PARAM7
    assert "Mission refused: item 1: takeoff altitude must be > 0" in _texts(gcs, n)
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
    assert gcs.wait_type("MISSION_REQUEST", seq=0)
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, **items[2]))
    assert gcs.wait_type("MISSION_REQUEST", seq=0)
    ack = _upload(gcs, items)
    assert ack.type == mav.MAV_MISSION_ACCEPTED


def test_a_stalled_upload_is_rerequested_then_cancelled_with_a_reason(gcs, vehicle):
    """As ArduPilot: the expected item re-requested every wall second, the upload cancelled 8 s after
    the last item (MAV_MISSION_OPERATION_CANCELLED and "Mission upload timeout"); the stored mission is
    untouched and the next upload works."""
    items = _items(gcs, vehicle, 3)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    assert gcs.wait_type("MISSION_REQUEST", seq=0)
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, **items[0]))
    t0 = gcs.wall
    reqs, ack, n = [], None, len(gcs.received)
    for _ in range(700):  # 14 s wall
        for m in gcs.step(0.02, advance_sim=False):
            if m.get_type() == "MISSION_REQUEST":
                reqs.append(gcs.wall - t0)
            if m.get_type() == "MISSION_ACK":
                ack = (m, gcs.wall - t0)
        if ack:
            break
    assert len(reqs) == 8 and all(0.999 <= b - a < 1.05 for a, b in zip(reqs, reqs[1:])), reqs   # seq 1, 7 retries
    assert ack[0].type == mav.MAV_MISSION_OPERATION_CANCELLED and abs(ack[1] - 8.0) < 0.05
    assert "Mission upload timeout: no item 1 of 3 for 8 s" in _texts(gcs, n)
    assert vehicle.mission == []
    assert _upload(gcs, items).type == mav.MAV_MISSION_ACCEPTED


def test_a_second_gcs_cannot_upload_clear_or_download_during_an_upload(core, gcs, vehicle):
    """Another GCS (another address and port, the same ids even) is DENIED, with the reason, until the
    first upload finishes or times out; a download, the uploader's own included, is DENIED meanwhile
    (ArduPilot's rule); the uploader may start over."""
    other = MemGcs(core, vehicle, peer="other")
    items = _items(gcs, vehicle, 3)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    assert gcs.wait_type("MISSION_REQUEST", seq=0)
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, **items[0]))
    assert gcs.wait_type("MISSION_REQUEST", seq=1)
    for msg in (other.mav.mission_count_encode(1, 1, 2, 0), other.mav.mission_clear_all_encode(1, 1, 0),
                other.mav.mission_item_int_encode(1, 1, **items[1])):
        other.send(msg)
        assert other.wait_type("MISSION_ACK").type == mav.MAV_MISSION_DENIED
    assert "Mission upload refused: an upload from system 255/190 is in progress (1 of 3 items)" in _texts(other)
    for who in (gcs, other):
        who.send(who.mav.mission_request_list_encode(1, 1, 0))
        assert who.wait_type("MISSION_ACK").type == mav.MAV_MISSION_DENIED
        who.send(who.mav.mission_request_int_encode(1, 1, 0, 0))
        assert who.wait_type("MISSION_ACK").type == mav.MAV_MISSION_DENIED
    assert "Mission download refused: an upload is in progress (1 of 3 items)" in _texts(gcs)
    assert _upload(gcs, items).type == mav.MAV_MISSION_ACCEPTED      # the uploader starts over and finishes
    assert _upload(other, _items(other, vehicle, 2)).type == mav.MAV_MISSION_ACCEPTED
    assert len(vehicle.mission) == 2


def test_a_refused_clear_says_why(gcs, vehicle, monkeypatch):
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    monkeypatch.setattr(vehicle, "check_mission", lambda items: Result.failed(
        "Mission clear refused: the mission is running (item 2); leave AUTO first"))
    n = len(gcs.received)
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ERROR
    assert _texts(gcs, n) == ["Mission clear refused: the mission is running (item 2); leave AUTO first"]
    assert len(vehicle.mission) == 4


def test_stray_items_get_an_error_but_late_duplicates_do_not(gcs, vehicle):
    items = _items(gcs, vehicle, 2)
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, **items[1]))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ERROR
    assert _texts(gcs) == ["Mission item 1 ignored: no upload in progress"]
    assert _upload(gcs, items).type == mav.MAV_MISSION_ACCEPTED
    n = len(gcs.received)
    gcs.send(gcs.mav.mission_item_int_encode(1, 1, **items[1]))    # the last item again, just after the ACK
    gcs.step(0.02, n=10)
    assert not [m for m in gcs.received[n:] if m.get_type() in ("MISSION_ACK", "STATUSTEXT")]


def test_absurd_count_clear_and_types(gcs, vehicle):
    gcs.send(gcs.mav.mission_count_encode(1, 1, 60000, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_NO_SPACE
    assert _texts(gcs) == ["Mission of 60000 items refused: only 724 are supported"]
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_count_encode(1, 1, 0, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED and vehicle.mission == []
    assert _upload(gcs, _items(gcs, vehicle)).type == mav.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED and vehicle.mission == []
    # a mission type without a store (3 is none of MISSION, FENCE, RALLY) is refused with its reason
    n = len(gcs.received)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 3))
    ack = gcs.wait_type("MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_UNSUPPORTED and ack.mission_type == 3
    assert _texts(gcs, n) == ["Mission type 3 upload refused: this vehicle keeps no mission type 3 items"]
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, 3))
    cnt = gcs.wait_type("MISSION_COUNT")
    assert cnt.count == 0 and cnt.mission_type == 3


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
def test_one_upload_at_a_time_and_other_peers_cannot_disturb_it(vehicle, outbox, gcs_enc, snapshot):
    server = MissionServer(vehicle, outbox, snapshot, vehicle.origin, retry_s=1.0, timeout_s=3.0)
    items = _items(None, vehicle, 2)
    server.on_count(as_received(gcs_enc.mission_count_encode(1, 1, 2, 0)), "a", 0.0, 0.0)
    server.on_item(as_received(gcs_enc.mission_item_int_encode(1, 1, **items[0]), 254), "b", 0.1, 0.0)
    server.on_item(as_received(gcs_enc.mission_item_int_encode(1, 1, **items[0])), "a", 0.2, 0.0)
    server.poll(1.1, 0.0)                            # 0.9 s since the last request: not yet
    server.poll(1.3, 0.0)                            # re-request seq 1
    server.on_item(as_received(gcs_enc.mission_item_int_encode(1, 1, **items[1])), "a", 1.4, 0.0)
    got = [(p, m.get_type(), getattr(m, "seq", None)) for p, m in drained(outbox) if m.get_type() != "STATUSTEXT"]
    assert got == [("a", "MISSION_REQUEST", 0), ("b", "MISSION_ACK", None), ("a", "MISSION_REQUEST", 1),
                   ("a", "MISSION_REQUEST", 1), ("a", "MISSION_ACK", None)]
    assert len(vehicle.mission) == 2
    server.on_count(as_received(gcs_enc.mission_count_encode(1, 1, 2, 0)), "a", 10.0, 0.0)
    assert server.next_due() == (math.inf, 11.0)
    for wall in (11.0, 12.0, 13.0):
        server.poll(wall, 0.0)
    got = [m.get_type() for _, m in drained(outbox)]
    assert got == ["MISSION_REQUEST"] * 3 + ["STATUSTEXT", "MISSION_ACK"]   # 2 retries, then cancelled
    assert server.uploads == {} and server.next_due() == (math.inf, math.inf)
    assert len(vehicle.mission) == 2                 # the stored mission is untouched
