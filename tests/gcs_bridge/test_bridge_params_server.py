"""The PARAM protocol server: paced list download, read by name/index, checked sets; through the
router, then the service alone with the wall clock fired by hand."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import as_received, drained
from gcs_bridge.params_server import ParamServer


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


def test_list_is_paced_by_wall_time_per_peer(server, vehicle, outbox, gcs_enc):
    n = len(vehicle.params)
    server.on_request_list(as_received(gcs_enc.param_request_list_encode(1, 1)), "a", 0.0, 0.0)
    server.poll(10.0, 0.0)
    assert len(drained(outbox)) == 5                        # a full bucket: one burst
    server.poll(10.035, 0.0)
    assert len(drained(outbox)) == 3                        # then 100 per wall second
    server.on_request_list(as_received(gcs_enc.param_request_list_encode(1, 1)), "b", 0.0, 0.0)
    server.on_request_list(as_received(gcs_enc.param_request_list_encode(1, 1)), "a", 0.0, 0.0)  # a restarts
    assert server.pending == 2 * n
    got = []
    wall = 10.035
    while server.pending:
        wall += 0.01
        server.poll(wall, 0.0)
        got += drained(outbox)
    a = [m.param_index for p, m in got if p == "a"]
    assert a == list(range(n)) and len([p for p, _ in got if p == "b"]) == n
    assert all(m.param_count == n for _, m in got)


def test_set_accepted_is_announced_to_all_refused_only_to_the_sender(server, vehicle, outbox, gcs_enc):
    server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"RTL_ALT", 1200, 9)), "a", 0.0, 0.0)
    (peer, pv), = drained(outbox)
    assert peer is None and pv.param_id == "RTL_ALT" and pv.param_value == 1200
    server.on_set(as_received(gcs_enc.param_set_encode(1, 1, b"RTL_ALT", 5, 9)), "a", 0.0, 0.0)
    *texts, (peer, pv) = drained(outbox)
    assert {p for p, _ in texts} == {"a"} and peer == "a"
    assert "RTL_ALT" in "".join(m.text for _, m in texts) and {m.get_type() for _, m in texts} == {"STATUSTEXT"}
    assert pv.param_value == 1200 and vehicle.params["RTL_ALT"] == 1200
