"""MAVLink FTP as ArduPilot serves it (``libraries/GCS_MAVLink/GCS_FTP.cpp``), read-only, sans-IO.

What it serves is :mod:`gcs_bridge.ftp_files` (``/@PARAM/param.pck``, with ``?withdefaults=1``; the
onboard logs under ``/APM/LOGS``).

* Opcodes: ResetSessions, TerminateSession, OpenFileRO, ReadFile, BurstReadFile, ListDirectory
  (``D<name>`` / ``F<name>\\t<size>`` entries from the request's entry offset, NAK EndOfFile past the
  last), CalcFileCRC32 (ArduPilot's CRC), None; every other opcode (writes included: the tree is
  read-only) is NAKed UnknownCommand, so a client falls back at once.
* A reply carries the request's sequence number + 1; **a burst numbers every packet** (+1 each):
  QGroundControl drops a packet whose number it has already seen. A burst ends with a short packet
  (burst_complete set), after :data:`BURST_PACKETS` packets (burst_complete set: ask again), or, when
  the file ends on a packet boundary, with a NAK EndOfFile numbered after the last packet.
* **One session (one open file) at a time, owned by one client** (its peer, system and component),
  as ArduPilot 4.5 has one: while it is in use (a request or a reply within :data:`SESSION_TIMEOUT_S`),
  another client's OpenFileRO is refused with NAK NoSessionsAvailable (MAVProxy waits and retries)
  and its reads with InvalidSession; its Terminate/ResetSessions are ACKed and close nothing. It is
  never taken over; idle that long it may be, idle :data:`KILL_S` it is closed. ListDirectory and
  CalcFileCRC32 need no session.
* A repeated request (the same client and session, numbered one below the last reply) is answered
  with that reply again, as ArduPilot does when a GCS lost it.
* **Paced by the link**: a burst goes out from :meth:`FtpServer.poll`, at most :data:`PER_POLL`
  packets a poll and :data:`RATE_HZ` a wall second, and only while the link has room
  (``Outbox.tx_space``: a TCP client's queue; :class:`gcs_bridge.pacing.Pacer`). A request costs a bounded amount of work per tick, so
  no request, nor twenty a second, can crowd out telemetry; a new request of the session replaces its
  burst. (ArduPilot runs FTP in a thread of its own, a burst paced by free TX space and a third of a
  serial link's bandwidth.)
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from gcs_bridge.ftp_files import (ERR_EOF, ERR_FAIL, ERR_INVALID_DATA_SIZE, ERR_INVALID_SESSION, ERR_NO_SESSIONS,
                                  ERR_UNKNOWN_COMMAND, FtpFileError, release)
from gcs_bridge.pacing import Pacer

OP_None, OP_TerminateSession, OP_ResetSessions, OP_ListDirectory, OP_OpenFileRO, OP_ReadFile = 0, 1, 2, 3, 4, 5
OP_CalcFileCRC32, OP_BurstReadFile = 14, 15
OP_Ack, OP_Nack = 128, 129
HDR = struct.Struct("<HBBBBBBI")   # seq, session, opcode, size, req_opcode, burst_complete, pad, offset
PAYLOAD = 251
MAX_DATA = PAYLOAD - HDR.size      # 239
SESSION_TIMEOUT_S = 3.0            # ArduPilot's FTP_SESSION_TIMEOUT: in use while active this recently
KILL_S = 20.0                      # ArduPilot's FTP_SESSION_KILL_TIMEOUT
BURST_PACKETS = 2000               # ArduPilot's transfer_size: packets of one BurstReadFile
RATE_HZ = 2000.0                   # burst packets a wall second (~480 kB/s: a 1 MB log in ~2 s)
PER_POLL = 20                      # burst packets a poll at most
MIN_SPACE = 4 * (PAYLOAD + 25)     # bytes the link must be able to take for a burst to go on
_REFUSED = object()


@dataclass
class _Request:
    seq: int
    session: int
    opcode: int
    size: int
    offset: int
    data: bytes

    def path(self) -> str | None:
        """The path of a request that names one (None: none given, NAK InvalidDataSize)."""
        if self.size == 0:
            return None
        return self.data.split(b"\x00", 1)[0].decode("ascii", errors="replace")


@dataclass
class _Session:
    client: tuple            # (peer, system, component)
    sid: int
    data: object             # the open file's contents (bytes, or a buffer that slices)
    last_wall: float


@dataclass
class _Burst:
    client: tuple
    seq: int                 # the number of its next packet
    session: int
    offset: int
    chunk: int
    sent: int = 0


class FtpServer:
    def __init__(self, files, outbox):
        """``files``: the served tree (:class:`gcs_bridge.ftp_files.FtpFiles`); ``outbox``: the shared
        :class:`gcs_bridge.outbox.Outbox`."""
        self.files = files
        self.out = outbox
        self._session: _Session | None = None
        self._burst: _Burst | None = None
        self._last: tuple | None = None       # (client, session, seq, reply args) of the last single reply
        self._pace = Pacer(outbox, RATE_HZ, PER_POLL, MIN_SPACE)
        self._wall = 0.0

    # ------------------------------------------------------------------------------- replies
    def _send(self, client, seq, session, opcode, req_opcode, payload=b"", offset=0, burst_complete=0,
              remember=True) -> None:
        peer, sysid, compid = client
        hdr = HDR.pack(seq & 0xFFFF, session, opcode, len(payload), req_opcode, burst_complete, 0, offset)
        self.out.send(self.out.enc.file_transfer_protocol_encode(
            0, sysid, compid, list((hdr + payload).ljust(PAYLOAD, b"\x00"))), peer)
        if remember:
            self._last = (client, session, seq & 0xFFFF, (opcode, req_opcode, payload, offset, burst_complete))
        s = self._session
        if s is not None and s.client == client:
            s.last_wall = self._wall

    def _ack(self, client, req: _Request, payload=b"", offset=0) -> None:
        self._send(client, req.seq + 1, req.session, OP_Ack, req.opcode, payload, offset)

    def _nak(self, client, req: _Request, err: int, offset=0) -> None:
        self._send(client, req.seq + 1, req.session, OP_Nack, req.opcode, bytes([err]), offset)

    # ------------------------------------------------------------------------------- requests
    def on_message(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """One FILE_TRANSFER_PROTOCOL request: answered at once, a burst started (sent by :meth:`poll`)."""
        raw = bytes(msg.payload)
        if len(raw) < HDR.size:
            return
        seq, session, opcode, size, _req, _bc, _pad, offset = HDR.unpack(raw[:HDR.size])
        req = _Request(seq, session, opcode, size, offset, raw[HDR.size:HDR.size + min(size, MAX_DATA)])
        client = (peer, msg.get_srcSystem(), msg.get_srcComponent())
        self._wall = float(wall_time)
        if opcode in (OP_Ack, OP_Nack):
            return                                        # ours echoed, or a confused client: eat it
        last = self._last
        if last is not None and last[0] == client and last[1] == session and (seq + 1) & 0xFFFF == last[2] \
                and last[3][1] == opcode:
            self._send(client, last[2], session, *last[3])  # the client lost our reply: the same again
            return
        if size > MAX_DATA:
            self._nak(client, req, ERR_INVALID_DATA_SIZE)
            return
        handler = self._HANDLERS.get(opcode)
        if handler is None:
            self._nak(client, req, ERR_UNKNOWN_COMMAND)
            return
        handler(self, client, req)

    def _named(self, client, req, fn):
        """``fn(path)`` for a request that names a path; a missing path or the tree's refusal is
        NAKed (InvalidDataSize, the error's code) and gives _REFUSED."""
        path = req.path()
        if path is None:
            self._nak(client, req, ERR_INVALID_DATA_SIZE)
            return _REFUSED
        try:
            return fn(path)
        except FtpFileError as e:
            self._nak(client, req, e.code)
            return _REFUSED

    def _in_use_by_other(self, client) -> bool:
        s = self._session
        return s is not None and s.client != client and self._wall - s.last_wall < SESSION_TIMEOUT_S

    def _close(self) -> None:
        s, self._session = self._session, None
        self._burst = None
        if s is not None:
            release(s.data)

    def _none(self, client, req):
        self._ack(client, req)

    def _terminate(self, client, req):
        s = self._session
        if s is not None and s.client == client and (req.opcode == OP_ResetSessions or s.sid == req.session):
            self._close()
        self._ack(client, req)

    def _open(self, client, req):
        if self._in_use_by_other(client):
            self._nak(client, req, ERR_NO_SESSIONS)
            return
        s = self._session
        if s is not None and s.client == client and self._wall - s.last_wall < SESSION_TIMEOUT_S:
            self._nak(client, req, ERR_FAIL)              # one file per session (ArduPilot)
            return
        data = self._named(client, req, self.files.open)
        if data is _REFUSED:
            return
        self._close()                                     # (an idle session of another client's)
        self._session = _Session(client, req.session, data, self._wall)
        self._ack(client, req, struct.pack("<I", len(data)))

    def _owned(self, client, req) -> _Session | None:
        """The session of a read, or None (NAKed InvalidSession: not this client's, or none open)."""
        s = self._session
        if s is None or s.client != client or s.sid != req.session:
            self._nak(client, req, ERR_INVALID_SESSION)
            return None
        s.last_wall = self._wall
        return s

    def _read(self, client, req):
        s = self._owned(client, req)
        if s is None:
            return
        part = s.data[req.offset:req.offset + min(MAX_DATA, req.size)]
        if not part:
            self._nak(client, req, ERR_EOF, req.offset)
        else:
            self._ack(client, req, bytes(part), req.offset)

    def _burst_read(self, client, req):
        s = self._owned(client, req)
        if s is None:
            return
        if req.offset >= len(s.data):
            self._burst = None
            self._nak(client, req, ERR_EOF, req.offset)
            return
        self._burst = _Burst(client, req.seq + 1, req.session, req.offset, min(MAX_DATA, req.size or MAX_DATA))

    def _list(self, client, req):
        entries = self._named(client, req, self.files.listing)
        if entries is _REFUSED:
            return
        payload = b""
        entries = entries[req.offset:]
        for e in entries:
            if len(payload) + len(e) + 1 > MAX_DATA:
                break
            payload += e + b"\x00"
        if not payload:
            self._nak(client, req, ERR_EOF, req.offset)
        else:
            self._ack(client, req, payload, req.offset)

    def _crc(self, client, req):
        crc = self._named(client, req, self.files.crc32)
        if crc is not _REFUSED:
            self._ack(client, req, struct.pack("<I", crc))

    _HANDLERS = {OP_None: _none, OP_TerminateSession: _terminate, OP_ResetSessions: _terminate,
                 OP_OpenFileRO: _open, OP_ReadFile: _read, OP_BurstReadFile: _burst_read,
                 OP_ListDirectory: _list, OP_CalcFileCRC32: _crc}

    # ------------------------------------------------------------------------------- pacing
    def poll(self, wall_time: float, sim_time: float) -> None:
        """Send the running burst's next packets (paced), close a session idle for KILL_S."""
        self._wall = wall_time
        b = self._burst
        if b is None:
            s = self._session
            if s is not None and self._wall - s.last_wall > KILL_S:
                self._close()
            return
        self._pace.refill(self._wall)
        while self._burst is b and self._pace.take(b.client[0]):
            self._burst_packet(b)

    def _burst_packet(self, b: _Burst) -> None:
        data = self._session.data
        part = bytes(data[b.offset:b.offset + b.chunk])
        if not part:                                  # the file ended on a packet boundary
            self._send(b.client, b.seq, b.session, OP_Nack, OP_BurstReadFile, bytes([ERR_EOF]), b.offset,
                       remember=False)
            self._burst = None
            return
        b.sent += 1
        complete = len(part) < b.chunk or b.sent >= BURST_PACKETS
        self._send(b.client, b.seq, b.session, OP_Ack, OP_BurstReadFile, part, b.offset, int(complete),
                   remember=False)
        b.offset += len(part)
        b.seq += 1
        if complete:
            self._burst = None

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: a burst's next packets, an idle session's end."""
        if self._burst is not None:
            return math.inf, self._pace.next_wall(self._wall)
        if self._session is not None:
            return math.inf, self._session.last_wall + KILL_S
        return math.inf, math.inf
