"""What the router takes from one UDP peer (issue 30, part 2): load is shed by priority, bulk first, then
control, never the heartbeat; through the router with the wall clock fired by hand, then the frame
walk alone."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge.admission import PEER_BURST, PEER_RATE_HZ, split_frames


def _frames(enc):
    beat = enc.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(enc)
    read = enc.param_request_read_encode(1, 1, b"RTL_ALT", -1).pack(enc)
    bulk = enc.vision_position_estimate_encode(1, 0.1, 0, -5, 0, 0, 0).pack(enc)
    return beat, read, bulk


def test_a_flood_from_one_peer_loses_bulk_first_then_control_never_its_heartbeats(core, vehicle):
    enc = mav.MAVLink(None, 255, 190)
    beat, read, bulk = _frames(enc)
    answered = []
    real = core.params.on_request_read
    core.routes["PARAM_REQUEST_READ"] = (None, lambda *a: answered.append(1) or real(*a))
    wall, sent_beats = 100.0, 0
    # 3 wall s of a 5,000 frames/s flood from one port: bulk telemetry, a control request every 10th
    # frame, a GCS heartbeat every 0.5 s (in a datagram of its own, and packed with bulk)
    for i in range(15000):
        wall += 1.0 / 5000
        if i % 2500 == 0:
            core.receive(beat, "router", wall, 0.0)
            core.receive(bulk + beat + bulk, "router", wall, 0.0)
            sent_beats += 2
        core.receive(read if i % 10 == 0 else bulk, "router", wall, 0.0)
    assert len(vehicle.gcs_beats) == sent_beats                          # every heartbeat
    assert len(answered) >= 0.95 * 1500                                  # control: nearly all of it
    bulk_sent = 13500 + sent_beats                                       # (2 in each packed datagram)
    bulk_taken = 15000 + 2 * sent_beats - core.stats["rx_rate_limited"] - len(answered) - sent_beats
    assert bulk_taken <= 0.5 * PEER_BURST + 3 * (PEER_RATE_HZ - 500) + 10 < 0.2 * bulk_sent   # bulk: shed
    # then 2 wall s of control alone, 10 requests a datagram, 10,000 a second: control is shed too, the
    # heartbeats (packed among the requests) still are not
    n0, b0 = len(answered), len(vehicle.gcs_beats)
    for i in range(2000):
        wall += 1.0 / 1000
        core.receive(read * 5 + beat + read * 5 if i % 250 == 0 else read * 10, "router", wall, 0.0)
    assert len(vehicle.gcs_beats) - b0 == 8
    assert len(answered) - n0 <= PEER_BURST + 2 * PEER_RATE_HZ + 10 < 20000
    before = core.stats["rx_rate_limited"]
    for _ in range(50):
        core.receive(read, "gcs", wall, 0.0)
    assert core.stats["rx_rate_limited"] == before                       # another peer: its own budget


def test_the_frame_walk_splits_datagrams_by_their_headers():
    enc = mav.MAVLink(None, 255, 190)
    beat, read, bulk = _frames(enc)
    v1 = mav.MAVLink(None, 255, 190)
    old = v1.heartbeat_encode(6, 8, 0, 0, 0).pack(v1, force_mavlink1=True)
    spans = split_frames(beat + old + read)
    assert [m for _, _, m in spans] == [0, 0, mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ]
    assert spans[1] == (len(beat), len(beat) + len(old), 0)
    signer = mav.MAVLink(None, 255, 190)
    signer.signing.secret_key = bytes(32)
    signer.signing.sign_outgoing = True
    signed = signer.heartbeat_encode(6, 8, 0, 0, 0).pack(signer)
    assert split_frames(signed + read) == [(0, len(signed), 0), (len(signed), len(signed) + len(read), 20)]
    assert split_frames(b"garbage") is None and split_frames(beat[:-1]) is None and split_frames(b"") == []
