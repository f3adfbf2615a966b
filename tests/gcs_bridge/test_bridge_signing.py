"""MAVLink 2 signing per the specification (gcs_bridge/signing.py), with frames signed by pymavlink:
replay protection per signing stream (not per UDP source), the persisted timestamp and the restart
rule, forged frames, and which unsigned traffic is accepted.

Issue 10, hole 2: "the same signed frame sent from a new source port is accepted; after a restart a
frame recorded before it is accepted". The first two tests fail on the old core (a parser, and so a
stream table, per peer; nothing persisted)."""
from __future__ import annotations

import json
import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode
from gcs_bridge.core import MavlinkCore
from gcs_bridge.signing import (NEW_STREAM_WINDOW, RESTART_LEAP, SIGNING_EPOCH, SigningState,
                                signing_key_from_passphrase, wall_to_timestamp)
from slung_sitl.testing import free_port

KEY = signing_key_from_passphrase("hardening")
WALL = 1.75e9


class _Sink:
    def __init__(self):
        self.frames = []

    def write(self, b):
        self.frames.append(bytes(b))


def signer(key=KEY, wall=WALL, sysid=255, compid=190, link_id=0):
    """A pymavlink GCS encoder that signs with ``key`` from the wall time ``wall``."""
    sink = _Sink()
    enc = mav.MAVLink(sink, sysid, compid)
    enc.signing.secret_key = key
    enc.signing.sign_outgoing = True
    enc.signing.link_id = link_id
    enc.signing.timestamp = wall_to_timestamp(wall)
    return enc, sink


def mode_frame(enc, sink, mode=4):
    enc.send(enc.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, mode, 0, 0, 0, 0, 0))
    return sink.frames.pop()


def acks(core, wall=WALL):
    parser = mav.MAVLink(None)
    out = []
    for peer, f in core.poll(wall, 0.0):
        for m in parser.parse_buffer(f) or []:
            if m.get_type() == "COMMAND_ACK":
                out.append((peer, m))
    return out


def signed_core(vehicle, **kw):
    return MavlinkCore(vehicle, sysid=1, origin=vehicle.origin, signing_key=KEY, wall_time=WALL, **kw)


def test_a_replayed_frame_is_refused_from_a_new_source_port(vehicle):
    """Hole 2a: replay protection per (link id, system, component), shared by every peer."""
    core = signed_core(vehicle)
    enc, sink = signer()
    frame = mode_frame(enc, sink)
    core.receive(frame, ("udp", 0, ("127.0.0.1", 40001)), WALL, 0.0)
    assert vehicle.mode == Mode.GUIDED and len(acks(core)) == 1
    vehicle.mode = Mode.STABILIZE
    core.receive(frame, ("udp", 0, ("127.0.0.1", 40002)), WALL + 1, 0.0)     # same frame, new port
    core.receive(frame, ("tcp", 7), WALL + 1, 0.0)                           # or another link
    assert vehicle.mode == Mode.STABILIZE and acks(core) == []
    assert core.stats["rx_rejected_signature"] == 2 and core.signing.rejected["replay"] == 2
    # the next frame of the same GCS (a greater timestamp) is accepted from anywhere
    core.receive(mode_frame(enc, sink), ("udp", 0, ("127.0.0.1", 40003)), WALL + 2, 0.0)
    assert vehicle.mode == Mode.GUIDED


def test_a_frame_recorded_before_a_restart_is_refused_after_it(vehicle, tmp_path):
    """Hole 2b: the timestamp persists; at start it is saved + 1 minute (the restart rule)."""
    path = tmp_path / "signing.json"
    core = signed_core(vehicle, signing_path=path)
    enc, sink = signer()
    recorded = mode_frame(enc, sink)
    core.receive(recorded, "gcs", WALL, 0.0)
    assert vehicle.mode == Mode.GUIDED
    core.poll(WALL + 0.1, 0.0)
    core.close()                                           # a clean stop saves the timestamp
    assert json.loads(path.read_text())["timestamp"] >= wall_to_timestamp(WALL)
    vehicle.mode = Mode.STABILIZE
    again = signed_core(vehicle, signing_path=path)        # restarted 2 s later
    again.receive(recorded, "gcs", WALL + 2, 0.0)
    assert vehicle.mode == Mode.STABILIZE and again.signing.rejected["old_stream"] == 1
    # a GCS signing with the present time gets through
    enc2, sink2 = signer(wall=WALL + 2 + RESTART_LEAP / 1e5)
    again.receive(mode_frame(enc2, sink2), "gcs", WALL + 2, 0.0)
    assert vehicle.mode == Mode.GUIDED


def test_the_timestamp_is_saved_periodically_so_a_hard_kill_leaves_one_period_open(vehicle, tmp_path):
    path = tmp_path / "signing.json"
    core = signed_core(vehicle, signing_path=path)
    core.poll(WALL, 0.0)
    saved = json.loads(path.read_text())["timestamp"]
    core.poll(WALL + 3, 0.0)                               # within the save period: not rewritten
    assert json.loads(path.read_text())["timestamp"] == saved
    core.poll(WALL + 11, 0.0)
    assert json.loads(path.read_text())["timestamp"] > saved
    # no close(): "kill -9"; every frame older than the last save is still refused after a restart
    enc, sink = signer(wall=WALL + 5)
    old = mode_frame(enc, sink)
    again = signed_core(vehicle, signing_path=path)
    again.receive(old, "gcs", WALL + 12, 0.0)
    assert vehicle.mode != Mode.GUIDED


def test_a_timestamp_that_cannot_be_saved_is_told_to_the_gcs(vehicle, tmp_path):
    """Issue 30, part 7: every storage failure reaches the GCS (before: only the log)."""
    (tmp_path / "state").write_text("a file where the folder should be")
    core = signed_core(vehicle, signing_path=tmp_path / "state" / "signing.json")
    out = core.poll(WALL, 0.0)
    texts = [m.text for _, f in out for m in mav.MAVLink(None).parse_buffer(f) or [] if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Signing timestamp not saved: signing.json") for t in texts), texts
    assert "signing" in core.health                        # SYS_STATUS: LOGGING unhealthy


def test_a_forged_frame_cannot_lock_the_real_gcs_out(vehicle):
    """pymavlink moves a stream's timestamp before it checks the signature; here a frame with a bad
    signature and a far-future timestamp changes nothing."""
    core = signed_core(vehicle)
    evil, sink = signer(key=signing_key_from_passphrase("wrong"), wall=WALL + 10 * 365 * 86400)
    core.receive(mode_frame(evil, sink, mode=6), "attacker", WALL, 0.0)
    assert vehicle.mode == Mode.STABILIZE and core.signing.rejected["bad_signature"] == 1
    enc, sink = signer()
    core.receive(mode_frame(enc, sink), "gcs", WALL, 0.0)
    assert vehicle.mode == Mode.GUIDED


def test_a_new_stream_more_than_a_minute_behind_is_refused(vehicle):
    core = signed_core(vehicle)
    late, sink = signer(wall=WALL - NEW_STREAM_WINDOW / 1e5 - 1)
    core.receive(mode_frame(late, sink), "gcs", WALL, 0.0)
    assert vehicle.mode == Mode.STABILIZE
    ok, sink = signer(wall=WALL - 30, link_id=3)          # 30 s behind: a new stream, accepted
    core.receive(mode_frame(ok, sink), "gcs", WALL, 0.0)
    assert vehicle.mode == Mode.GUIDED


def test_only_radio_status_is_accepted_unsigned(vehicle):
    core = signed_core(vehicle)
    plain = mav.MAVLink(None, 255, 190)
    core.receive(plain.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(plain),
                 "gcs", WALL, 0.0)
    assert vehicle.gcs_beats == []
    assert core.gcs_link._last_wall is None               # an unsigned heartbeat keeps no link alive
    core.receive(plain.radio_status_encode(200, 190, 100, 90, 80, 0, 0).pack(plain), "gcs", WALL, 0.0)
    assert core.stats["rx_rejected_signature"] == 1 and core.stats["rx_frames"] == 1


def test_outgoing_timestamps_are_one_clock_above_every_accepted_one(vehicle):
    """The local timestamp follows the wall clock and every accepted frame, and never goes back."""
    core = signed_core(vehicle)
    ahead, sink = signer(wall=WALL + 500)                  # a GCS whose clock runs 500 s ahead
    core.receive(mode_frame(ahead, sink), "gcs", WALL, 0.0)
    stamps = [int.from_bytes(f[-12:-6], "little") for _, f in core.poll(WALL + 1, 0.0)]
    assert stamps and min(stamps) > wall_to_timestamp(WALL + 500) and stamps == sorted(set(stamps))


def test_unreadable_timestamp_file_starts_from_the_clock_and_says_so(tmp_path):
    path = tmp_path / "signing.json"
    path.write_text("[" * 100000)
    s = SigningState(KEY, path, WALL)
    assert s.timestamp == wall_to_timestamp(WALL) and "unreadable" in s.warnings[0]


def test_signed_link_over_udp_refuses_a_replay_from_another_socket(live):
    """The same, for real: pymavlink sockets, the frame re-sent from a second source port."""
    port = free_port()
    r = live(outs=[("127.0.0.1", port)], signing_key=KEY)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", port))
    gcs.settimeout(3.0)
    _, vaddr = gcs.recvfrom(65535)
    enc, sink = signer(wall=time.time())
    frame = mode_frame(enc, sink)
    gcs.sendto(frame, vaddr)
    deadline = time.time() + 10               # (a loaded machine may take a while to run the vehicle's loop)
    while r.vehicle.mode != Mode.GUIDED and time.time() < deadline:
        time.sleep(0.02)
    assert r.vehicle.mode == Mode.GUIDED
    r.vehicle.mode = Mode.STABILIZE
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))
    other.sendto(frame, vaddr)
    deadline = time.time() + 10               # until the replay has been read (and refused)
    while r.core.signing.rejected["replay"] == 0 and time.time() < deadline:
        time.sleep(0.02)
    assert r.vehicle.mode == Mode.STABILIZE and r.core.signing.rejected["replay"] == 1
    gcs.close()
    other.close()
    assert SIGNING_EPOCH == 1420070400
