"""Shared fixtures of the gcs_bridge tests: an in-memory GCS talking to a MavlinkCore over a FakeVehicle,
and the pieces to drive one microservice alone (a real Outbox whose frames are decoded, messages as
the router hands them over)."""
from __future__ import annotations

import socket

import pytest
from fakes import FakeVehicle
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge.core import MavlinkCore
from gcs_bridge.identity import LOAD_COMPID, load_sysid_for
from gcs_bridge.outbox import Outbox
from gcs_bridge.runner import Runner
from gcs_bridge.snapshot import TelemetrySnapshot
from gcs_bridge.tlog import TlogWriter
from slung_sitl.testing import free_port  # the test kit's one port helper


class _Buf:
    def __init__(self):
        self.data = bytearray()

    def write(self, b):
        self.data += b


class MemGcs:
    """A GCS (sysid 255) wired to a core in memory; the clocks are advanced by hand."""

    def __init__(self, core: MavlinkCore, vehicle: FakeVehicle, sysid=255, compid=190, peer="gcs"):
        self.core, self.vehicle, self.peer = core, vehicle, peer
        self._buf = _Buf()
        self.mav = mav.MAVLink(self._buf, sysid, compid)
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.wall = 1000.0
        self.received: list = []
        self.pending: list = []  # received but not yet looked at by wait()

    def send(self, msg, mavlink1=False):
        self.pending.clear()  # answers to this message come after it
        self._buf.data.clear()
        self.mav.send(msg, force_mavlink1=mavlink1)
        self.send_raw(bytes(self._buf.data))

    def send_raw(self, data: bytes):
        self.core.receive(data, self.peer, self.wall, self.vehicle.time_s)

    def step(self, dt=0.02, n=1, advance_sim=True):
        got = []
        for _ in range(n):
            self.wall += dt
            if advance_sim:
                self.vehicle.advance(dt)
            for peer, frame in self.core.poll(self.wall, self.vehicle.time_s):
                if peer is None or peer == self.peer:
                    for m in self.parser.parse_buffer(frame) or []:
                        if m.get_type() != "BAD_DATA":
                            got.append(m)
        self.received += got
        self.pending += got
        return got

    def wait(self, pred, timeout=5.0, dt=0.02):
        """Step until a received message satisfies ``pred``; returns it (or None)."""
        t = 0.0
        while True:
            while self.pending:
                m = self.pending.pop(0)
                if pred(m):
                    return m
            if t >= timeout:
                return None
            self.step(dt)
            t += dt

    def wait_type(self, type_, timeout=5.0, **fields):
        def pred(m):
            return m.get_type() == type_ and all(getattr(m, k) == v for k, v in fields.items())
        return self.wait(pred, timeout)

    def texts(self, start: int = 0) -> list[str]:
        """The STATUSTEXTs received from ``received[start]`` on, their 50-byte chunks joined (one id)."""
        return joined_texts(self.received[start:])

    def command(self, cmd, *params, confirmation=0, target_component=1, target_system=1):
        p = list(params) + [0.0] * (7 - len(params))
        self.send(self.mav.command_long_encode(target_system, target_component, cmd, confirmation, *p))
        return self.wait_type("COMMAND_ACK", command=cmd)


# ------------------------------------------------------------------ one service alone
_GCS_ENC = mav.MAVLink(None, 255, 190)


def joined_texts(messages) -> list[str]:
    """The STATUSTEXTs among ``messages``, their 50-byte chunks joined (one id)."""
    out, ids = [], {}
    for m in messages:
        if m.get_type() != "STATUSTEXT":
            continue
        if m.id and m.id in ids:
            out[ids[m.id]] += m.text
        else:
            ids[m.id] = len(out)
            out.append(m.text)
    return out


def as_received(msg, sysid: int = 255, compid: int = 190):
    """``msg`` (from any ``*_encode``) as the router hands it to a service: packed by system
    ``sysid``/``compid`` and parsed back (so ``get_srcSystem`` and friends are set)."""
    enc = mav.MAVLink(None, sysid, compid)
    return mav.MAVLink(None).decode(bytearray(msg.pack(enc)))


def drained(outbox: Outbox) -> list:
    """What ``outbox`` queued, as ``(peer, message)`` oldest first; the queue is emptied."""
    parser = mav.MAVLink(None)
    return [(peer, parser.decode(bytearray(f))) for peer, f in outbox.drain()]


def make_outbox(sysid: int = 1, **kw) -> Outbox:
    return Outbox(sysid, 1, load_sysid_for(sysid), LOAD_COMPID, **kw)


@pytest.fixture
def gcs_enc():
    """A GCS's encoder (system 255, component 190) for building messages."""
    return _GCS_ENC


@pytest.fixture
def outbox():
    return make_outbox()


@pytest.fixture
def snapshot(vehicle, outbox):
    return TelemetrySnapshot(vehicle, outbox.stats)


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture
def vehicle(tmp_path):
    return FakeVehicle(state_dir=tmp_path)


@pytest.fixture
def core(vehicle):
    return MavlinkCore(vehicle, sysid=1, origin=vehicle.origin)


@pytest.fixture
def gcs(core, vehicle):
    return MemGcs(core, vehicle)


def free_udp_port() -> int:
    return free_port(socket.SOCK_DGRAM)


def free_tcp_port() -> int:
    return free_port(socket.SOCK_STREAM)


@pytest.fixture
def live(tmp_path):
    """Start a Runner (FakeVehicle, real sockets) in a background thread; yields a factory."""
    made = []

    def make(outs=None, tcp_port=None, speedup=1.0, tlog=False, signing_key=None, vehicle=None):
        v = vehicle or FakeVehicle(state_dir=tmp_path / f"veh{len(made)}")
        tl = TlogWriter(tmp_path / "run.tlog") if tlog else None
        r = Runner(v, speedup=speedup, outs=outs or [], tcp_port=tcp_port, tlog=tl, signing_key=signing_key)
        made.append(r)
        r.start()
        return r

    yield make
    for r in made:
        r.close()
        assert r.error is None, r.error
