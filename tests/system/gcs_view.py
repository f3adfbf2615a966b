"""The ground station's view of a link under attack, over a real UDP socket: what issue 30 measures.

:class:`GcsView` is a GCS of its own (system 255 unless told): a UDP socket on the loopback, a thread
that reads everything the vehicle sends (wall-clock arrival times of its HEARTBEATs, GLOBAL_POSITION_INTs,
PARAM_VALUEs, STATUSTEXTs, COMMAND_ACKs) and, when ``beat``, sends a GCS heartbeat every wall second.
:meth:`GcsView.link_ok` asserts the measure of the issue over a window: heartbeat gaps at most 1.5 s,
GLOBAL_POSITION_INT within 10 % of its rate.

:data:`ATTACKER_PRELUDE` is the start of every attacker script (run in its own process, so that its
sending does not share the test process's interpreter with the view)."""
from __future__ import annotations

import select
import socket
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

GPI_HZ = 5.0            # the vehicle's default GLOBAL_POSITION_INT rate (gcs_bridge/telemetry.py)
MAX_GAP_S = 1.5
RATE_TOLERANCE = 0.10

ATTACKER_PRELUDE = """
import socket, struct, sys, time
from pymavlink.dialects.v20 import ardupilotmega as mav
host, port = sys.argv[1], int(sys.argv[2])
"""


class GcsView(threading.Thread):
    """A GCS on ``port`` (0: an ephemeral one) that talks to ``vehicle`` (an address; None: the
    address of the first datagram the vehicle sends here, when ``port`` is one of its ``--out``)."""

    def __init__(self, port: int = 0, vehicle=None, sysid: int = 255, beat: bool = True):
        super().__init__(daemon=True, name="gcs-view")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind(("127.0.0.1", port))
        self.port = self.sock.getsockname()[1]
        self.vehicle = vehicle
        self.beat = beat
        self.enc = mav.MAVLink(None, sysid, 190)
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self.heartbeats: list[float] = []
        self.modes: list[tuple[float, int, int]] = []     # (t, custom_mode, base_mode)
        self.gpi: list[float] = []
        self.params: dict[int, float] = {}                # param index -> first arrival
        self.param_count: int | None = None
        self.texts: list[tuple[float, int, str]] = []
        self._chunks: dict[int, list[str]] = {}
        self.acks: list[tuple[float, object]] = []
        self.other: list[tuple[float, object]] = []       # what a test asked to keep (``keep``)
        self.keep: set[str] = set()
        self.datagrams = 0

    # ---------------------------------------------------------------------------------- life
    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        self._halt.set()
        if self.is_alive():
            self.join(2.0)
        self.sock.close()

    def wait_vehicle(self, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while not self.heartbeats:
            assert time.monotonic() < end, "the vehicle never sent a HEARTBEAT to the GCS"
            time.sleep(0.05)

    def send(self, msg) -> None:
        """Pack ``msg`` (any ``*_encode``) as this GCS and send it to the vehicle."""
        with self._lock:
            data = msg.pack(self.enc)
        if self.vehicle is not None:
            try:
                self.sock.sendto(data, self.vehicle)
            except OSError:
                pass

    @property
    def mav(self):
        return self.enc

    def run(self) -> None:
        next_beat = time.monotonic()
        while not self._halt.is_set():
            now = time.monotonic()
            if self.beat and self.vehicle is not None and now >= next_beat:
                next_beat = now + 1.0
                self.send(self.enc.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
            try:
                r, _, _ = select.select([self.sock], [], [], max(0.0, min(0.05, next_beat - now)))
            except (OSError, ValueError):
                return
            if not r:
                continue
            for _ in range(1000):
                try:
                    data, addr = self.sock.recvfrom(65535, socket.MSG_DONTWAIT)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    return
                if self.vehicle is None:
                    self.vehicle = addr
                self.datagrams += 1
                t = time.monotonic()
                for m in self.parser.parse_buffer(data) or []:
                    self._record(t, m)

    def _record(self, t: float, m) -> None:
        kind = m.get_type()
        src = (m.get_srcSystem(), m.get_srcComponent())
        if kind == "HEARTBEAT" and src == (1, 1):
            self.heartbeats.append(t)
            self.modes.append((t, m.custom_mode, m.base_mode))
        elif kind == "GLOBAL_POSITION_INT" and src == (1, 1):
            self.gpi.append(t)
        elif kind == "PARAM_VALUE":
            self.params.setdefault(m.param_index, t)
            self.param_count = m.param_count
        elif kind == "STATUSTEXT":                         # a long text comes in chunks of 50 (id, chunk_seq)
            if not m.id:
                self.texts.append((t, m.severity, m.text))
            else:
                parts = self._chunks.setdefault(m.id, [])
                parts.append(m.text)
                if len(m.text) < 50:
                    self.texts.append((t, m.severity, "".join(self._chunks.pop(m.id))))
        elif kind == "COMMAND_ACK":
            self.acks.append((t, m))
        if kind in self.keep:
            self.other.append((t, m))

    # ---------------------------------------------------------------------------- measures
    def max_gap(self, t0: float, t1: float) -> float:
        """The longest wall time without a vehicle HEARTBEAT in [t0, t1] (the window's edges count)."""
        inside = [t for t in self.heartbeats if t0 <= t <= t1]
        points = [t0, *inside, t1]
        return max(b - a for a, b in zip(points, points[1:]))

    def gpi_hz(self, t0: float, t1: float) -> float:
        return sum(1 for t in self.gpi if t0 <= t <= t1) / (t1 - t0)

    def link_ok(self, t0: float, t1: float, what: str) -> dict:
        """Assert the GCS's view over [t0, t1]: heartbeat gaps <= 1.5 s, GLOBAL_POSITION_INT within
        10 % of its rate. Returns the figures (for the test's message and docs/mavlink.md)."""
        gap, hz = self.max_gap(t0, t1), self.gpi_hz(t0, t1)
        figures = {"window_s": round(t1 - t0, 1), "max_heartbeat_gap_s": round(gap, 2), "gpi_hz": round(hz, 2)}
        assert gap <= MAX_GAP_S, f"{what}: the GCS saw no heartbeat for {gap:.2f} s ({figures})"
        assert abs(hz - GPI_HZ) <= RATE_TOLERANCE * GPI_HZ, \
            f"{what}: GLOBAL_POSITION_INT at {hz:.2f} Hz instead of {GPI_HZ:g} ({figures})"
        return figures

    def failsafe_texts(self, since: float = 0.0) -> list[str]:
        return [txt for t, _, txt in self.texts if t >= since and "failsafe" in txt.lower()]

    def wait(self, pred, timeout: float, what: str):
        end = time.monotonic() + timeout
        while True:
            v = pred()
            if v:
                return v
            assert time.monotonic() < end, f"timed out after {timeout:g} s waiting for {what}"
            time.sleep(0.02)


def rss_mb(pid: int) -> float:
    """The resident set of process ``pid`` (MB, from /proc)."""
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError(f"no VmRSS for {pid}")


def vehicle_socket(client) -> tuple[str, int]:
    """The address of the vehicle's socket that talks to the kit's ``client`` (what its udpin learned)."""
    return next(iter(client.conn.clients))
