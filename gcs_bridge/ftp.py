"""A minimal, read-only MAVLink FTP server: serves ``@PARAM/param.pck`` (ArduPilot's packed
parameter file), so MAVProxy's default FTP parameter download succeeds at once.

Every other file is answered with NAK FileNotFound, every write/list op with NAK UnknownCommand,
so clients fall back immediately instead of timing out. One session at a time (id 0..255 echoed).

Packed parameter format (as ArduPilot's AP_Filesystem_Param and MAVProxy's ``param_ftp`` decoder):
header ``<HHH`` (magic 0x671b, count, total), then per parameter: type byte (1 int8, 2 int16,
3 int32, 4 float), a byte ``(len(name)-1) << 4 | common_prefix_len``, the name's new suffix, the
little-endian value.
"""
from __future__ import annotations

import struct

OP_TerminateSession, OP_ResetSessions, OP_ListDirectory, OP_OpenFileRO, OP_ReadFile = 1, 2, 3, 4, 5
OP_BurstReadFile = 15
OP_Ack, OP_Nack = 128, 129
ERR_Fail, ERR_InvalidDataSize, ERR_InvalidSession, ERR_EndOfFile = 1, 3, 4, 6
ERR_UnknownCommand, ERR_FileNotFound = 7, 10
HDR = struct.Struct("<HBBBBBBI")
MAX_DATA = 239
PARAM_MAGIC = 0x671B


def pack_params(store) -> bytes:
    """The ``@PARAM/param.pck`` contents for a ParamStore (in its index order)."""
    out = bytearray(struct.pack("<HHH", PARAM_MAGIC, len(store), len(store)))
    last = b""
    for name, value in store.items():
        d = store.definition(name)
        nb = name.encode("ascii")
        common = 0
        while common < min(len(nb), len(last), 15) and nb[common] == last[common]:
            common += 1
        if common == len(nb):  # the name must contribute at least one byte
            common -= 1
        suffix = nb[common:]
        if d.type == "int" and -2 ** 31 <= value < 2 ** 31:
            ptype, vbytes = 3, struct.pack("<i", int(value))
        else:
            ptype, vbytes = 4, struct.pack("<f", float(value))
        out += bytes([ptype, ((len(suffix) - 1) << 4) | common]) + suffix + vbytes
        last = nb
    return bytes(out)


class FtpServer:
    def __init__(self, store, outbox):
        """``store``: the ParamStore served as ``@PARAM/param.pck``; ``outbox``: the shared
        :class:`gcs_bridge.outbox.Outbox`."""
        self.store = store
        self.out = outbox
        self._file: bytes | None = None
        self._session = 0

    def _reply(self, msg, peer, req, opcode, payload=b"", offset=0, burst_complete=0, size=None):
        seq, session, req_op = req
        hdr = HDR.pack((seq + 1) & 0xFFFF, session, opcode, len(payload) if size is None else size,
                       req_op, burst_complete, 0, offset)
        data = (hdr + payload).ljust(251, b"\x00")
        self.out.send(self.out.enc.file_transfer_protocol_encode(0, msg.get_srcSystem(), msg.get_srcComponent(),
                                                                 list(data)), peer)

    def _nak(self, msg, peer, req, err):
        self._reply(msg, peer, req, OP_Nack, bytes([err]))

    def on_message(self, msg, peer, wall_time: float, sim_time: float) -> None:
        """One FILE_TRANSFER_PROTOCOL request; its replies are queued at once."""
        raw = bytes(msg.payload)
        if len(raw) < HDR.size:
            return
        seq, session, opcode, size, _req, _bc, _pad, offset = HDR.unpack(raw[:HDR.size])
        data = raw[HDR.size:HDR.size + size]
        req = (seq, session, opcode)
        if opcode in (OP_TerminateSession, OP_ResetSessions):
            self._file = None
            self._reply(msg, peer, req, OP_Ack)
        elif opcode == OP_OpenFileRO:
            path = data.split(b"\x00", 1)[0].decode("ascii", errors="replace")
            if path.split("?", 1)[0] != "@PARAM/param.pck":
                self._nak(msg, peer, req, ERR_FileNotFound)
                return
            self._file = pack_params(self.store)
            self._session = session
            self._reply(msg, peer, req, OP_Ack, struct.pack("<I", len(self._file)))
        elif opcode in (OP_ReadFile, OP_BurstReadFile):
            if self._file is None or session != self._session:
                self._nak(msg, peer, req, ERR_InvalidSession)
                return
            if offset >= len(self._file):
                self._nak(msg, peer, req, ERR_EndOfFile)
                return
            chunk = max(1, min(MAX_DATA, size or MAX_DATA))
            if opcode == OP_ReadFile:
                self._reply(msg, peer, req, OP_Ack, self._file[offset:offset + chunk], offset)
                return
            ofs = offset
            while ofs < len(self._file):
                part = self._file[ofs:ofs + chunk]
                last = ofs + len(part) >= len(self._file)
                self._reply(msg, peer, req, OP_Ack, part, ofs, burst_complete=int(last))
                ofs += len(part)
        else:
            self._nak(msg, peer, req, ERR_UnknownCommand)
