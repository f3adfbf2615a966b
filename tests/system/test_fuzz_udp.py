"""Fuzz the running vehicle over real UDP while it flies: random and mutated frames at >= 1000/s.
The vehicle (`slung-sitl run`, its own process) must not crash, must keep beating and keep flying."""
from __future__ import annotations

import random
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from slung_sitl.testing import mavlink


def _seed_frames():
    """Valid frames a confused GCS might send: requests, parameter and mission traffic with absurd
    values (no mode, arm or navigation commands: the flight must go on)."""
    m = mav.MAVLink(None, 77, 190)
    msgs = [
        m.param_request_list_encode(1, 1),
        m.param_request_read_encode(1, 1, b"RTL_ALT", -1),
        m.param_request_read_encode(1, 1, b"", 30000),
        m.param_set_encode(1, 1, b"RTL_ALT", float("nan"), 9),
        m.param_set_encode(1, 1, b"WPNAV_SPEED", 1e30, 9),
        m.mission_count_encode(1, 1, 65535, 0),
        m.mission_item_int_encode(1, 1, 5, 6, 16, 0, 1, 0, 0, 0, 0, 2 ** 31 - 1, -2 ** 31, float("inf"), 0),
        m.mission_request_list_encode(1, 1, 1),
        m.mission_request_int_encode(1, 1, 9999, 0),
        m.command_long_encode(1, 1, 31337, 0, *([float("nan")] * 7)),
        m.command_long_encode(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 33, -7, 0, 0, 0, 0, 0),
        m.command_long_encode(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 99999, 0, 0, 0, 0, 0, 0),
        m.request_data_stream_encode(1, 1, 0, 30000, 1),
        m.file_transfer_protocol_encode(0, 1, 1, [random.randrange(256) for _ in range(251)]),
        m.timesync_encode(0, -5),
    ]
    return [bytes(x.pack(m)) for x in msgs]


def _fuzz_flying(seconds: float, sitl, seed: int):
    c = sitl.mavlink()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = random.Random(seed)
    try:
        c.takeoff(4, tolerance_m=0.5)
        target = next(iter(c.conn.clients))   # the vehicle's socket that talks to us
        frames = _seed_frames()
        sent = beats = 0
        alts = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            for _ in range(40):
                r = rng.random()
                if r < 0.3:
                    data = rng.choice(frames)
                elif r < 0.7:
                    f = bytearray(rng.choice(frames))
                    for _ in range(rng.randint(1, 4)):
                        f[rng.randrange(len(f))] = rng.randrange(256)
                    data = bytes(f[:rng.randrange(1, len(f) + 1)])
                elif r < 0.85:
                    data = rng.randbytes(rng.randint(0, 280))
                else:
                    n = rng.randint(0, 255)
                    data = bytes([0xFD, n, 0, 0, rng.randrange(256), 77, 190]) + rng.randbytes(3 + n + 2)
                sock.sendto(data, target)
                sent += 1
            while True:
                m = c.conn.recv_match(blocking=False)
                if m is None:
                    break
                if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
                    beats += 1
                    assert m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, "the vehicle disarmed"
                elif m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == 1:
                    alts.append(m.relative_alt / 1000.0)
            time.sleep(0.01)
        elapsed = time.monotonic() - t0
        assert sitl.alive, "the vehicle process died"
        assert sent / elapsed >= 1000, sent / elapsed
        assert beats >= int(elapsed) - 2, (beats, elapsed)      # 1 Hz heartbeats kept coming
        assert alts and min(alts[-20:]) > 3.0, alts[-20:]         # still flying at its altitude
        # and it still obeys a real GCS
        c.set_mode("LAND")
    finally:
        sock.close()


@pytest.mark.sitl(speedup=1)
def test_fuzz_while_flying_short(sitl):
    _fuzz_flying(5.0, sitl, seed=11)


@pytest.mark.slow
@pytest.mark.sitl(speedup=1)
def test_fuzz_while_flying_30s(sitl):
    _fuzz_flying(30.0, sitl, seed=12)
