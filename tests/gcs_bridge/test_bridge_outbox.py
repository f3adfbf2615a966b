"""The outgoing side shared by every service: STATUSTEXT chunking, the signing clock, frames that
cannot be encoded, the frame sink (.tlog)."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import drained, make_outbox
from gcs_bridge.signing import SIGNING_EPOCH, signing_key_from_passphrase


def test_long_statustext_is_chunked_under_one_id(outbox):
    text = "".join(chr(ord("a") + i % 26) for i in range(120))
    outbox.statustext(text, mav.MAV_SEVERITY_WARNING, peer="gcs")
    outbox.statustext("short")
    outbox.statustext(text)
    got = drained(outbox)
    first = [m for p, m in got[:3]]
    assert [p for p, _ in got[:3]] == ["gcs"] * 3
    assert [m.chunk_seq for m in first] == [0, 1, 2] and len({m.id for m in first}) == 1 and first[0].id > 0
    assert "".join(m.text for m in first) == text and all(m.severity == mav.MAV_SEVERITY_WARNING for m in first)
    assert got[3][1].text == "short" and got[3][1].id == 0 and got[3][0] is None
    assert got[4][1].id == first[0].id + 1          # the next chunked text has a new id


def test_frames_are_signed_with_the_wall_clock_and_never_go_back():
    key = signing_key_from_passphrase("secret")
    out = make_outbox(signing_key=key)
    out.wall_time = 1.7e9
    out.send(out.enc.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0))
    out.wall_time = 1.7e9 - 100.0                    # the wall clock stepped back
    out.send(out.enc.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0))
    frames = [f for _, f in out.drain()]
    stamps = [int.from_bytes(f[-12:-6], "little") for f in frames]
    assert stamps[0] == int((1.7e9 - SIGNING_EPOCH) * 1e5)
    assert stamps[1] > stamps[0]                     # replay protection: increasing on one stream
    checker = mav.MAVLink(None)
    checker.signing.secret_key = key
    assert [m.get_type() for f in frames for m in checker.parse_buffer(f) or []] == ["HEARTBEAT", "HEARTBEAT"]
    wrong = mav.MAVLink(None)
    wrong.signing.secret_key = signing_key_from_passphrase("other")
    wrong.robust_parsing = True
    assert [m.get_type() for m in wrong.parse_buffer(frames[0]) or []] != ["HEARTBEAT"]


def test_a_value_that_does_not_fit_is_dropped_not_raised(outbox):
    outbox.send(outbox.enc.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, -1, 0))
    assert outbox.drain() == [] and outbox.stats["handler_errors"] == 1
    outbox.send(outbox.enc.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, 0))
    (_, hb), = drained(outbox)
    assert hb.custom_mode == 4 and outbox.stats["tx_frames"] == 1


def test_frame_sink_sees_every_frame_and_cannot_break_the_link():
    seen = []

    def sink(wall, frame):
        seen.append((wall, frame))
        raise OSError("disk full")
    out = make_outbox(frame_sink=sink)
    out.wall_time = 1234.5
    out.statustext("x" * 60)                          # two frames
    frames = [f for _, f in out.drain()]
    assert len(frames) == 2 and seen == [(1234.5, frames[0]), (1234.5, frames[1])]


def test_repeated_text_held_back_for_repeat_s_then_counted(outbox):
    """A text a stream of GCS input triggers (a refused position target at 20 Hz) goes out once per
    REPEAT_S wall seconds per peer; the next one says how many were held back."""
    from gcs_bridge.outbox import REPEAT_S

    for k in range(100):                              # 5 s of targets at 20 Hz
        outbox.wall_time = 1000.0 + 0.05 * k
        outbox.statustext("Position target ignored: not flying", mav.MAV_SEVERITY_WARNING, "gcs", repeat_s=REPEAT_S)
    outbox.statustext("Position target ignored: not flying", mav.MAV_SEVERITY_WARNING, "other", repeat_s=REPEAT_S)
    outbox.wall_time = 1000.0 + REPEAT_S + 0.01
    outbox.statustext("Position target ignored: not flying", mav.MAV_SEVERITY_WARNING, "gcs", repeat_s=REPEAT_S)
    outbox.statustext("unrelated", mav.MAV_SEVERITY_INFO, "gcs")
    msgs = drained(outbox)
    texts = []
    for p, m in msgs:                                  # join the chunks of each text
        if m.chunk_seq == 0:
            texts.append([p, m.text])
        else:
            texts[-1][1] += m.text
    assert texts == [["gcs", "Position target ignored: not flying"],
                     ["other", "Position target ignored: not flying"],            # each peer hears it once
                     ["gcs", "Position target ignored: not flying (99 repeats suppressed)"],
                     ["gcs", "unrelated"]]
