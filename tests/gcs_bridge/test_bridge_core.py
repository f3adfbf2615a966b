"""The router (MavlinkCore) without sockets: parsing, signing, robustness; frames in from a pymavlink
encoder, replies decoded. The services have their own test files beside this one."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode
from gcs_bridge.core import BEATING_S, MAX_PEERS, MavlinkCore
from gcs_bridge.signing import SIGNING_EPOCH
from conftest import MemGcs


def test_signing_rejects_unsigned_accepts_signed(vehicle):
    key = bytes(range(32))
    core = MavlinkCore(vehicle, sysid=1, origin=vehicle.origin, signing_key=key)
    gcs = MemGcs(core, vehicle)
    gcs.wall = 1.7e9  # signing timestamps count from 2015
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    assert ack is None and vehicle.mode == Mode.STABILIZE
    assert core.stats["rx_rejected_signature"] >= 1
    gcs.mav.signing.secret_key = key
    gcs.mav.signing.sign_outgoing = True
    gcs.mav.signing.timestamp = int((gcs.wall - SIGNING_EPOCH) * 1e5)
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    assert ack._signed is False  # our parser has no key; the frame itself carries a signature
    assert ack.get_msgbuf()[2] & mav.MAVLINK_IFLAG_SIGNED


def test_mavlink1_input_accepted(gcs, vehicle):
    gcs.send(gcs.mav.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0), mavlink1=True)
    assert gcs.wait_type("COMMAND_ACK") is not None and vehicle.mode == Mode.GUIDED


def test_garbage_and_bad_crc_do_not_raise(gcs, vehicle):
    buf = bytearray()
    m = gcs.mav.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
    frame = bytearray(m.pack(gcs.mav))
    frame[-1] ^= 0xFF  # bad CRC
    gcs.send_raw(bytes(frame))
    gcs.send_raw(b"\xfd\x09")  # truncated
    gcs.send_raw(bytes(range(256)) * 4)
    assert vehicle.mode == Mode.STABILIZE
    assert gcs.core.stats["rx_bad"] >= 1
    # the link still works afterwards
    gcs.send(m)
    assert gcs.wait_type("COMMAND_ACK", command=mav.MAV_CMD_DO_SET_MODE) is not None
    del buf


def test_vehicle_exceptions_are_contained(gcs, vehicle):
    def boom(*a, **k):
        raise RuntimeError("boom")
    vehicle.arm = boom
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mav.MAV_RESULT_FAILED
    vehicle.telemetry = boom
    gcs.step(0.1, 20)  # no exception
    assert gcs.core.stats["handler_errors"] > 0


def test_routing_honours_addressing_and_drops_our_own_echo(gcs, vehicle):
    gcs.send(gcs.mav.param_set_encode(7, 1, b"RTL_ALT", 1500, 9))         # another system's parameter
    gcs.send(gcs.mav.param_set_encode(1, 5, b"RTL_ALT", 1600, 9))         # another component's
    gcs.send(gcs.mav.system_time_encode(0, 0))                            # routed nowhere
    echo = mav.MAVLink(None, 1, 1)                                        # a frame from ourselves
    gcs.send_raw(echo.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0).pack(echo))
    assert gcs.wait_type("COMMAND_ACK", timeout=0.3) is None and vehicle.mode == Mode.STABILIZE
    assert vehicle.params["RTL_ALT"] == 1000 and gcs.core.stats["handler_errors"] == 0
    gcs.send(gcs.mav.param_set_encode(0, 0, b"RTL_ALT", 1700, 9))         # broadcast
    assert gcs.wait_type("PARAM_VALUE").param_value == 1700


def test_datagrams_hold_whole_frames_streams_continue(core, vehicle):
    enc = mav.MAVLink(None, 255, 190)
    frame = enc.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0).pack(enc)
    core.receive(frame[:10], "udp", 1.0, 0.0)
    core.receive(frame[10:], "udp", 1.0, 0.0)          # UDP: a tail alone is not a frame
    assert vehicle.mode == Mode.STABILIZE
    core.receive(b"\xfd\x21\x00", "udp", 1.0, 0.0)      # a broken start must not swallow the next datagram
    core.receive(frame, "udp", 1.0, 0.0)
    assert vehicle.mode == Mode.GUIDED
    vehicle.mode = Mode.STABILIZE
    core.receive(frame[:10], "tcp", 1.0, 0.0, stream=True)
    core.receive(frame[10:], "tcp", 1.0, 0.0, stream=True)          # TCP: bytes continue
    assert vehicle.mode == Mode.GUIDED


def test_peer_table_is_bounded_keeps_a_beating_gcs_and_an_evicted_gcs_is_greeted_again(core, vehicle):
    enc = mav.MAVLink(None, 255, 190)
    beat = enc.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(enc)

    def greetings():
        return [p for p, f in core.poll(2.0, 0.0) for m in mav.MAVLink(None).parse_buffer(f) or []
                if m.get_type() == "STATUSTEXT"]
    core.receive(beat, "first", 1.0, 0.0)
    core.receive(beat, "first", 1.0, 0.0)
    assert greetings() == ["first"]
    for i in range(2 * MAX_PEERS):                  # newcomers while it beats: it stays
        core.receive(b"", ("other", i), 2.0, 0.0)
    assert len(core.peers) == MAX_PEERS and "first" in core.peers
    for i in range(MAX_PEERS):                      # silent for more than BEATING_S: it may go
        core.receive(b"", ("later", i), 1.0 + BEATING_S + 0.1, 0.0)
    assert len(core.peers) == MAX_PEERS and "first" not in core.peers
    greetings()
    core.receive(beat, "first", 10.0, 0.0)
    assert greetings() == ["first"]
