"""The cheap real-time path: the runner sleeps until something is due (no polling), the streams do
nothing while no timer is due and keep their rates exactly, each position is converted to geodetic
once per snapshot, and one poll's frames to one address go out in as few datagrams as fit."""
from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import free_udp_port
from fakes import FakeVehicle
from gcs_bridge.adapter import MAX_DATAGRAM, Adapter
from gcs_bridge.core import MavlinkCore
from gcs_bridge.runner import Runner
from gcs_bridge.telemetry import DEFAULT_RATES_HZ


def test_a_10_hz_stream_polled_at_50_hz_keeps_its_period_exactly(gcs):
    """Every stream runs on the grid of its interval: a due time 1e-16 s late (sums of intervals
    drift by ulps) must not slip a whole poll, and streams of related rates go out together."""
    got = []
    for k in range(1, 1001):                      # 20 s of 50 Hz polls (a navigation period each)
        got += [(k, m.get_type()) for m in gcs.step(0.02) if m.get_type() in ("ATTITUDE", "GLOBAL_POSITION_INT")
                and m.get_srcSystem() == 1]
    att = [k for k, t in got if t == "ATTITUDE"]
    gpi = [k for k, t in got if t == "GLOBAL_POSITION_INT"]
    assert len(att) == 201 and len(gpi) == 101     # at once on start, then on the grid
    assert {b - a for a, b in zip(att[1:], att[2:])} == {5} and all(k % 5 == 0 for k in att[1:])
    assert set(gpi[1:]) <= set(att[1:])            # 5 Hz with the 10 Hz stream: the same polls


def test_streams_take_no_snapshot_while_nothing_is_due(core, vehicle):
    calls = []
    real = vehicle.telemetry
    vehicle.telemetry = lambda: calls.append(vehicle.time_s) or real()
    core.poll(1000.0, 0.0)                        # everything starts at once
    sim_due, wall_due = core.next_due()
    assert 0.0 < sim_due <= 1.0 / max(DEFAULT_RATES_HZ.values()) + 1e-9
    calls.clear()
    t = 0.0
    while t + 0.01 < sim_due - 1e-6:              # polls before the next timer: nothing at all
        t += 0.01
        assert core.poll(1000.0 + t, t) == []
    assert calls == []
    assert core.poll(1000.0 + sim_due, sim_due)   # and at it, the streams due
    assert calls


def test_each_position_is_converted_once_per_snapshot(core, vehicle):
    conversions = []
    real = vehicle.origin.to_geodetic

    class Counting:
        def __getattr__(self, name):
            return getattr(vehicle.origin, name)

        def to_geodetic(self, e, n, u):
            conversions.append((e, n, u))
            return real(e, n, u)

    core.streams.frame.origin = Counting()
    vehicle.pos = [3.0, 4.0, 5.0]                 # (the fake's canister hangs 2 m below it, home at 0)
    out = core.poll(1000.0, 0.0)                  # GLOBAL_POSITION_INT, GPS_RAW_INT, VFR_HUD, ... at once
    names = [mav.MAVLink(None).decode(bytearray(f)).get_type() for _, f in out]
    assert {"GLOBAL_POSITION_INT", "GPS_RAW_INT", "VFR_HUD", "SCALED_PRESSURE", "HOME_POSITION"} <= set(names)
    # the vehicle, its home and the canister: three positions, three conversions
    assert len(conversions) == len(set(conversions)) == 3


def test_frames_of_one_poll_share_datagrams_in_order(vehicle):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    core = MavlinkCore(vehicle, sysid=1, origin=vehicle.origin)
    a = Adapter(core, outs=[("127.0.0.1", rx.getsockname()[1])])
    try:
        frames = [f for _, f in core.poll(1000.0, 0.0)]
        frames += [bytes(core.outbox.enc.statustext_encode(6, b"x" * 50).pack(core.outbox.enc)) for _ in range(20)]
        a.send([(None, f) for f in frames])
        data, sizes = b"", []
        while len(data) < sum(map(len, frames)):
            d = rx.recv(65536)
            sizes.append(len(d))
            data += d
        assert data == b"".join(frames)                     # every frame, in order
        assert max(sizes) <= MAX_DATAGRAM and len(sizes) < len(frames) / 5
        parser = mav.MAVLink(None)
        assert len(parser.parse_buffer(data)) == len(frames)
    finally:
        a.close()
        rx.close()


def test_the_runner_sleeps_until_something_is_due(tmp_path):
    """At speed-up 1 with the default streams the loop wakes a few tens of times per second (when a
    stream, the heartbeat or input is due), not once per control tick; the sim keeps the wall's pace."""
    v = FakeVehicle(state_dir=tmp_path)
    r = Runner(v, speedup=1.0, outs=[("127.0.0.1", free_udp_port())])
    polls = []
    real = r.core.poll
    r.core.poll = lambda w, s: polls.append(s) or real(w, s)
    try:
        r.run_until(timeout_wall=0.5)
        polls.clear()
        s0, w0 = v.time_s, time.monotonic()
        r.run_until(timeout_wall=2.0)
        wall = time.monotonic() - w0
    finally:
        r.close()
    assert len(polls) / wall < 40                  # (the control loop runs at 100 Hz here)
    assert 0.9 < (v.time_s - s0) / wall < 1.1


def _polls_per_s(tmp_path, beat_hz: float) -> tuple[float, int]:
    """(core polls per wall second, datagrams the vehicle received) over 2 s at speed-up 1, with a
    GCS sending HEARTBEATs at ``beat_hz`` (0: none) from its own thread."""
    import threading
    v = FakeVehicle(state_dir=tmp_path)
    gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs_sock.bind(("127.0.0.1", 0))
    r = Runner(v, speedup=1.0, outs=[("127.0.0.1", gcs_sock.getsockname()[1])])
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    beat = enc.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(enc)
    stop = threading.Event()

    def beats():
        while not stop.wait(1.0 / beat_hz):
            gcs_sock.sendto(beat, ("127.0.0.1", r.adapter.local_ports[0]))

    polls = []
    real = r.core.poll
    r.core.poll = lambda w, s: polls.append(s) or real(w, s)
    t = threading.Thread(target=beats, daemon=True) if beat_hz > 0 else None
    try:
        if t is not None:
            t.start()
        r.run_until(timeout_wall=0.5)
        polls.clear()
        w0 = time.monotonic()
        r.run_until(timeout_wall=2.0)
        wall = time.monotonic() - w0
    finally:
        stop.set()
        if t is not None:
            t.join(2.0)
        r.close()
        gcs_sock.close()
    return len(polls) / wall, r.adapter.rx_datagrams


def test_input_that_asks_for_no_answer_costs_no_wake(tmp_path):
    """A GCS's heartbeats (no answer due) are read as they arrive but do not wake the vehicle to catch
    up and poll: with 20 heartbeats a second the loop polls about as often as with none (before, every
    heartbeat cost a catch-up and a poll)."""
    quiet, _ = _polls_per_s(tmp_path / "a", 0.0)
    busy, received = _polls_per_s(tmp_path / "b", 20.0)
    assert received >= 40                          # the heartbeats did arrive (2.5 s at 20 Hz)
    assert busy < quiet + 5, (quiet, busy)         # not quiet + 20
