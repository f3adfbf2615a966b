"""The PARAM protocol server: paced list download, read by name/index, checked sets; through the
router, then the service alone with the wall clock fired by hand."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import as_received, drained
from gcs_bridge.params_server import SAVE_PERIOD_S, ParamServer


def _fetch_all(gcs, timeout=10.0):
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    got = {}
    count = None
    t = 0.0
    while t < timeout:
        for m in gcs.step(0.02):
            if m.get_type() == "PARAM_VALUE":
                got[m.param_index] = m
                count = m.param_count
        t += 0.02
        if count is not None and len(got) == count:
            break
    return got, count


def test_param_list_streamed_not_burst(gcs, vehicle):
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    first = [m for m in gcs.step(0.02) if m.get_type() == "PARAM_VALUE"]
    assert 0 < len(first) < len(vehicle.params)
    got, count = _fetch_all(gcs)
    assert count == len(vehicle.params) and len(got) == count
    m = got[vehicle.params.index("SYSID_THISMAV")]
    assert m.param_id == "SYSID_THISMAV" and m.param_type == mav.MAV_PARAM_TYPE_INT32 and m.param_value == 1.0
    m = got[vehicle.params.index("RTL_ALT")]
    assert m.param_type == mav.MAV_PARAM_TYPE_REAL32


def test_param_read_and_set(gcs, vehicle):
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"RTL_ALT", -1))
    m = gcs.wait_type("PARAM_VALUE")
    assert m.param_id == "RTL_ALT" and m.param_value == 1000 and m.param_index == vehicle.params.index("RTL_ALT")
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"", 3))
    assert gcs.wait_type("PARAM_VALUE").param_index == 3
    gcs.send(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", 1500, mav.MAV_PARAM_TYPE_REAL32))
    m = gcs.wait_type("PARAM_VALUE")
    assert m.param_value == 1500 and vehicle.params["RTL_ALT"] == 1500
    # out of range: refused, answered with the value in force, and a reason
    gcs.send(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", 1e9, mav.MAV_PARAM_TYPE_REAL32))
    m = gcs.wait_type("PARAM_VALUE")
    assert m.param_value == 1500
    assert any(x.get_type() == "STATUSTEXT" and "RTL_ALT" in x.text for x in gcs.received)
    gcs.send(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", float("nan"), mav.MAV_PARAM_TYPE_REAL32))
    assert gcs.wait_type("PARAM_VALUE").param_value == 1500
    gcs.send(gcs.mav.param_set_encode(1, 1, b"NO_SUCH_PARAM", 1, mav.MAV_PARAM_TYPE_REAL32))
    assert gcs.wait_type("PARAM_VALUE", timeout=0.3) is None
    # persisted
    assert '"RTL_ALT": 1500' in vehicle.params.path.read_text()


# ------------------------------------------------------------------------------ the service alone
@pytest.fixture
def server(vehicle, outbox):
    return ParamServer(vehicle.params, outbox, rate_hz=100.0, burst=5)


def _run(server, outbox, wall, until=lambda: False, dt=0.01, limit=10.0):
    got = []
    end = wall + limit
    while (server.pending or server._answers) and wall < end and not until():
        wall += dt
        server.poll(wall, 0.0)
        got += drained(outbox)
    return got, wall


def test_list_is_paced_by_wall_time_one_stream_per_link(server, vehicle, outbox, gcs_enc):
    n = len(vehicle.params)
    req = as_received(gcs_enc.param_request_list_encode(1, 1))
    server.on_request_list(req, ("udp", 0, ("127.0.0.1", 1)), 0.0, 0.0)
    server.poll(10.0, 0.0)
    first = drained(outbox)
    assert len(first) == 5                                  # a full bucket: one burst
    assert {p for p, _ in first} == {("udp", 0, None)}      # to every GCS of the link
    server.poll(10.035, 0.0)
    assert len(drained(outbox)) == 3                        # then 100 per wall second
    # 1,000 other ports of the same output ask too: one stream, which does not restart (it wraps), so
    # the table is owed once from now, not 1,000 times
    for port in range(2, 1002):
        server.on_request_list(req, ("udp", 0, ("127.0.0.1", port)), 10.035, 0.0)
    assert server.pending == n
    got, _ = _run(server, outbox, 10.035)
    idx = [m.param_index for _, m in got]
    assert sorted(idx) == list(range(n)) and idx[0] == 8    # each index once, from where it was
    assert all(m.param_count == n for _, m in got)


def test_links_share_the_rate_round_robin_and_a_full_link_waits(server, vehicle, outbox, gcs_enc):
    n = len(vehicle.params)
    req = as_received(gcs_enc.param_request_list_encode(1, 1))
    room = {"tcp": 0.0}
    outbox.space_of = lambda peer: room["tcp"] if peer == ("tcp", 7) else float("inf")
    server.on_request_list(req, ("udp", 0, ("127.0.0.1", 1)), 0.0, 0.0)
    server.on_request_list(req, ("tcp", 7), 0.0, 0.0)
    server.on_request_list(req, "test-peer", 0.0, 0.0)
    got, wall = _run(server, outbox, 10.0, limit=0.3)
    dests = [p for p, _ in got]
    assert ("tcp", 7) not in dests                          # its queue is full: nothing for it
    assert abs(dests.count(("udp", 0, None)) - dests.count("test-peer")) <= 1   # round robin
    room["tcp"] = 1e6
    got, _ = _run(server, outbox, wall)
    assert len([1 for p, _ in got if p == ("tcp", 7)]) == n


def test_a_set_is_answered_once_it_is_on_disk(server, vehicle, outbox, gcs_enc):
    path = vehicle.params.path
    server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"RTL_ALT", 1200, 9)), "a", 0.0, 0.0)
    assert drained(outbox) == [] and vehicle.params["RTL_ALT"] == 1200     # in force, not yet answered
    server.poll(1.0, 0.0)
    (peer, pv), = drained(outbox)
    assert peer is None and pv.param_id == "RTL_ALT" and pv.param_value == 1200   # announced to all
    assert '"RTL_ALT": 1200' in path.read_text()
    # a burst within the save period: one write after it, one answer per parameter
    for v in (1300, 1400, 1500):
        server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"RTL_ALT", v, 9)), "a", 1.01, 0.0)
    server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"WPNAV_SPEED", 400, 9)), "b", 1.02, 0.0)
    server.poll(1.05, 0.0)
    assert drained(outbox) == [] and '"RTL_ALT": 1200' in path.read_text()
    assert server.next_due()[1] == pytest.approx(1.0 + SAVE_PERIOD_S)
    server.poll(1.0 + SAVE_PERIOD_S, 0.0)
    answers = [(p, m.param_id, m.param_value) for p, m in drained(outbox)]
    assert answers == [(None, "RTL_ALT", 1500), (None, "WPNAV_SPEED", 400)]
    assert '"RTL_ALT": 1500' in path.read_text() and '"WPNAV_SPEED": 400' in path.read_text()


def test_a_set_that_cannot_be_saved_is_answered_and_said(server, vehicle, outbox, gcs_enc, tmp_path):
    vehicle.params.path = tmp_path / "nowhere" / "params.json"
    (tmp_path / "nowhere").write_text("a file where the folder should be")
    server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"RTL_ALT", 1200, 9)), "a", 0.0, 0.0)
    server.poll(1.0, 0.0)
    msgs = [m for _, m in drained(outbox)]
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert texts and texts[0].startswith("Parameters not saved: params.json")
    assert [m.param_value for m in msgs if m.get_type() == "PARAM_VALUE"] == [1200]
    assert "parameters" in server.health


def test_set_refused_only_to_the_sender_at_once(server, vehicle, outbox, gcs_enc):
    server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"RTL_ALT", 9000, 9)), "a", 0.0, 0.0)   # > max 8000
    *texts, (peer, pv) = drained(outbox)
    assert {p for p, _ in texts} == {"a"} and peer == "a"
    assert "RTL_ALT" in "".join(m.text for _, m in texts) and {m.get_type() for _, m in texts} == {"STATUSTEXT"}
    assert pv.param_value == 1000 and vehicle.params["RTL_ALT"] == 1000
