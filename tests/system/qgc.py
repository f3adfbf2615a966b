"""QGroundControl's transfer state machines, over a :class:`gcs_view.GcsView`'s socket, as the system
tests drive them (QGC itself needs a display; these follow its source, each step named after it):

* :class:`QgcFtp`: FTPManager's download (``src/Vehicle/FTPManager.cc``): OpenFileRO, BurstReadFile and
  its sequence checks, the retry on a time-out, ResetSessions;
* :class:`QgcLogDownload`: the Onboard Logs page over the log protocol
  (``src/AnalyzeView/LogDownloadController.cc``): LOG_REQUEST_LIST 0..0xffff and the missing entries
  asked again, then a log chunk by chunk (512 bins of 90 bytes), each chunk's first gap asked again
  500 ms after the last packet or when a packet lands just before bins already there, the next chunk
  asked when one is whole.
"""
from __future__ import annotations

import struct
import time

OPEN, BURST, RESET, LIST, ACK, NAK = 4, 15, 2, 3, 128, 129
ACK_TIMEOUT_S = 1.0           # FTPManager's _ackOrNakTimeoutMsecs
DATA_LEN = 90                 # MAVLINK_MSG_LOG_DATA_FIELD_DATA_LEN
TABLE_BINS = 512              # MAVLinkLogDownloadData::kTableBins
CHUNK = TABLE_BINS * DATA_LEN
LOG_TIMEOUT_S = 0.5           # LogDownloadController::kTimeOutMs


class QgcFtp:
    """QGroundControl's FTPManager download state machine, over a :class:`GcsView`'s socket."""

    def __init__(self, view):
        self.view = view
        self.expected = 0              # _expectedIncomingSeqNumber
        self.retries = 0
        view.keep = {"FILE_TRANSFER_PROTOCOL"}
        self.seen = 0

    def _request(self, opcode, session=0, size=0, offset=0, data=b"", retry=False):
        if retry:
            self.expected -= 2
            self.retries += 1
        seq = self.expected + 1         # outgoing is one past the last incoming
        self.expected += 2
        hdr = struct.pack("<HBBBBBBI", seq & 0xFFFF, session, opcode, size, 0, 0, 0, offset)
        self.view.send(self.view.mav.file_transfer_protocol_encode(0, 1, 1, list((hdr + data).ljust(251, b"\0"))))

    def _next(self, timeout=ACK_TIMEOUT_S):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            got = self.view.other[self.seen:]
            for i, (_, m) in enumerate(got):
                raw = bytes(m.payload)
                seq, ses, op, size, req, bc, _, ofs = struct.unpack("<HBBBBBBI", raw[:12])
                if ((self.expected - 1) - seq) & 0xFFFF < 0x7FFF:   # an old packet: disregarded
                    continue
                self.seen += i + 1
                return seq, ses, op, size, req, bc, ofs, raw[12:12 + size]
            self.seen += len(got)
            time.sleep(0.002)
        return None

    def download(self, path: bytes) -> bytes:
        self._request(OPEN, size=len(path), data=path)
        r = self._next()
        assert r is not None and r[2] == ACK and r[4] == OPEN and r[0] == self.expected, r
        session, size = r[1], struct.unpack("<I", r[7][:4])[0]
        data = bytearray()
        self._request(BURST, session, 239, 0)
        while True:
            r = self._next()
            if r is None:                                  # _burstReadFileTimeout: the same request again
                assert self.retries < 3, "retries exceeded"
                self._request(BURST, session, 239, len(data), retry=True)
                continue
            seq, _, op, n, req, complete, ofs, payload = r
            if req != BURST:
                continue
            if op == NAK:
                assert payload[:1] == b"\x06" and seq == self.expected, r   # EOF, in sequence
                break
            assert seq >= self.expected and ofs == len(data), (r, self.expected, len(data))
            data += payload
            if complete:
                self.expected = seq
                self._request(BURST, session, 239, len(data))
            else:
                self.expected = seq + 1
        self._request(RESET)
        r = self._next()
        assert r is not None and r[2] == ACK and r[4] == RESET
        assert len(data) == size
        return bytes(data)

    def list_directory(self, path: bytes) -> list[bytes] | int:
        """FTPManager's ListDirectory from entry 0 on: the entries, or the NAK's error code."""
        out: list[bytes] = []
        while True:
            self._request(LIST, size=len(path), offset=len(out), data=path)
            r = self._next()
            assert r is not None and r[4] == LIST, r
            if r[2] == NAK:
                return out if r[7][:1] == b"\x06" else r[7][0]     # EOF: the listing is complete
            out += [e for e in r[7].split(b"\0") if e]


class QgcLogDownload:
    """LogDownloadController over a :class:`GcsView` (ids from 1: QGC's ``_apmOffset`` for ArduPilot).
    ``drop(ofs)``: packets the "radio" loses (by offset, each once), to see the gaps asked again."""

    def __init__(self, view, drop=None):
        self.view = view
        view.keep |= {"LOG_ENTRY", "LOG_DATA"}
        self.seen = 0
        self.drop = drop or (lambda ofs: False)
        self._dropped: set[int] = set()
        self.requests = 0             # LOG_REQUEST_DATAs sent (the chunks and the gaps asked again)

    def _new(self):
        got = self.view.other[self.seen:]
        self.seen += len(got)
        return [m for _, m in got]

    def _request(self, log_id, ofs, count):
        self.requests += 1
        self.view.send(self.view.mav.log_request_data_encode(1, 1, log_id, ofs, count))

    def entries(self, timeout: float = 5.0) -> dict:
        """``refresh()``: id -> LOG_ENTRY of every log (size > 0), the missing ones asked again (3 tries)."""
        self._new()
        self.view.send(self.view.mav.log_request_list_encode(1, 1, 0, 0xFFFF))
        got: dict = {}
        num, tries, last = None, 0, time.monotonic()
        while True:
            for m in self._new():
                if m.get_type() != "LOG_ENTRY":
                    continue
                last = time.monotonic()
                if m.num_logs == 0:
                    return {}
                num = m.num_logs
                if m.size > 0:
                    got[m.id] = m
            if num is not None and len(got) == num:
                return got
            if time.monotonic() - last > (LOG_TIMEOUT_S if num else timeout):
                assert tries < 3, f"log list incomplete: {sorted(got)} of {num}"
                tries += 1
                missing = [i for i in range(1, (num or 0) + 1) if i not in got] or [1]
                self.view.send(self.view.mav.log_request_list_encode(1, 1, missing[0], missing[-1]))
                last = time.monotonic()
            time.sleep(0.002)

    def download(self, log_id: int, size: int, timeout: float = 60.0) -> bytes:
        """``_prepareLogDownload`` and ``_logData``: the log, chunk by chunk."""
        data = bytearray(size)
        chunks = -(-size // CHUNK)
        chunk, table = 0, None

        def bins(c):
            n = min(CHUNK, size - c * CHUNK)
            return -(-n // DATA_LEN)

        def missing():                       # _findMissingData: the first gap of the chunk
            start = table.index(False)
            end = table.index(True, start) if True in table[start:] else len(table)
            self._request(log_id, chunk * CHUNK + start * DATA_LEN, (end - start) * DATA_LEN)

        table = [False] * bins(0)
        self._new()
        self._request(log_id, 0, len(table) * DATA_LEN)
        last = time.monotonic()
        end = last + timeout
        while True:
            assert time.monotonic() < end, f"log {log_id}: chunk {chunk} of {chunks} not done in {timeout:g} s"
            for m in self._new():
                if m.get_type() != "LOG_DATA" or m.id != log_id or m.ofs % DATA_LEN or m.ofs // CHUNK != chunk:
                    continue
                if self.drop(m.ofs) and m.ofs not in self._dropped:
                    self._dropped.add(m.ofs)
                    continue
                last = time.monotonic()
                b = (m.ofs - chunk * CHUNK) // DATA_LEN
                data[m.ofs:m.ofs + m.count] = bytes(m.data[:m.count])
                table[b] = True
                if all(table):
                    if chunk + 1 == chunks:
                        return bytes(data)
                    chunk += 1
                    table = [False] * bins(chunk)
                    self._request(log_id, chunk * CHUNK, len(table) * DATA_LEN)
                elif b < len(table) - 1 and table[b + 1]:
                    missing()
            if time.monotonic() - last > LOG_TIMEOUT_S:
                last = time.monotonic()
                missing()
            time.sleep(0.001)
