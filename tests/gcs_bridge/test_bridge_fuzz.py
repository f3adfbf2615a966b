"""Fuzz the core with random and mutated frames: never an exception, heartbeats keep coming."""
from __future__ import annotations

import random
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import MemGcs
from fakes import FakeVehicle
from gcs_bridge.core import MavlinkCore


def _valid_frames(gcs):
    m = gcs.mav
    msgs = [
        m.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0),
        m.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0),
        m.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
        m.command_long_encode(1, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 5),
        m.command_long_encode(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0),
        m.command_long_encode(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 1000, 0, 0, 0, 0, 0),
        m.command_int_encode(1, 1, 6, mav.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, float("nan"), 1, 2, 3),
        m.param_request_list_encode(1, 1),
        m.param_request_read_encode(1, 1, b"RTL_ALT", -1),
        m.param_set_encode(1, 1, b"RTL_ALT", 1e30, 9),
        m.mission_count_encode(1, 1, 65535, 0),
        m.mission_count_encode(1, 1, 3, 0),
        m.mission_item_int_encode(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0, 473977419, 85455938, 10),
        m.mission_item_encode(1, 1, 2, 3, 16, 0, 1, 0, 0, 0, 0, float("nan"), float("inf"), -1e30),
        m.mission_request_list_encode(1, 1, 0),
        m.mission_request_int_encode(1, 1, 7, 0),
        m.mission_clear_all_encode(1, 1, 0),
        m.mission_set_current_encode(1, 1, 9999),
        m.request_data_stream_encode(1, 1, 0, 200, 1),
        m.set_mode_encode(1, 1, 9),
        m.set_position_target_local_ned_encode(0, 1, 1, 1, 0, float("nan"), 1, 2, 3, 4, 5, 6, 7, 8, 9, 10),
        m.set_position_target_global_int_encode(0, 1, 1, 6, 0, 2 ** 31 - 1, -2 ** 31, 1e9, 0, 0, 0, 0, 0, 0, 0, 0),
        m.file_transfer_protocol_encode(0, 1, 1, [random.randrange(256) for _ in range(251)]),
        m.timesync_encode(0, 5),
    ]
    return [bytes(x.pack(m)) for x in msgs]


def _fuzz(seconds: float, seed: int):
    rng = random.Random(seed)
    vehicle = FakeVehicle()
    core = MavlinkCore(vehicle, sysid=1, origin=vehicle.origin)
    gcs = MemGcs(core, vehicle)
    frames = _valid_frames(gcs)
    sent = 0
    beats = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        for _ in range(50):
            kind = rng.random()
            if kind < 0.3:
                data = rng.choice(frames)
            elif kind < 0.7:
                f = bytearray(rng.choice(frames))
                for _ in range(rng.randint(1, 4)):
                    f[rng.randrange(len(f))] = rng.randrange(256)
                if rng.random() < 0.3:
                    f = f[:rng.randrange(len(f))]
                data = bytes(f)
            elif kind < 0.85:
                data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 300)))
            else:  # valid header, random payload, random (likely unknown) msg id, fixed CRC garbage
                n = rng.randint(0, 255)
                data = bytes([0xFD, n, 0, 0, rng.randrange(256), 255, 190]) + rng.randbytes(3) + rng.randbytes(n + 2)
            core.receive(data, ("fuzz", rng.randrange(4)), gcs.wall, vehicle.time_s, stream=rng.random() < 0.2)
            sent += 1
        for m in gcs.step(0.01):
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                beats += 1
    elapsed = time.monotonic() - t0
    return sent / elapsed, beats, vehicle.time_s, core.stats


def test_fuzz_short():
    rate, beats, sim_s, stats = _fuzz(4.0, seed=1)
    assert rate >= 1000, rate
    assert beats >= int(sim_s) - 1 and beats >= 1
    assert stats["rx_bad"] > 0 and stats["rx_frames"] > 0


@pytest.mark.slow
def test_fuzz_long():
    rate, beats, sim_s, stats = _fuzz(30.0, seed=2)
    assert rate >= 1000
    assert beats >= int(sim_s) - 1
