"""MAVLink FTP as ArduPilot serves it (issue 24, part 4): @PARAM/param.pck (with defaults) as MAVProxy
decodes it, numbered burst packets, paced by the link, ListDirectory, CalcFileCRC32, one session
owned by one client; through the router, then the service alone with the wall clock fired by hand."""
from __future__ import annotations

import struct
import zlib

import pytest
from MAVProxy.modules.lib.param_ftp import ftp_param_decode

from conftest import as_received, drained
from gcs_bridge import ftp as F
from gcs_bridge.ftp import FtpServer
from gcs_bridge.ftp_files import Directory, FtpFiles, pack_params, vehicle_files

OPEN, READ, BURST, LIST, CRC, TERM, RESET = 4, 5, 15, 3, 14, 1, 2
ACK, NAK = 128, 129


def _ftp(gcs, seq, opcode, size=0, offset=0, payload=b"", session=0):
    hdr = struct.pack("<HBBBBBBI", seq, session, opcode, size, 0, 0, 0, offset)
    data = (hdr + payload).ljust(251, b"\x00")
    gcs.send(gcs.mav.file_transfer_protocol_encode(0, 1, 1, list(data)))


def _replies(msgs):
    """(seq, opcode, req_opcode, size, burst_complete, offset, data) of each FTP reply."""
    out = []
    for m in msgs:
        if m.get_type() == "FILE_TRANSFER_PROTOCOL":
            raw = bytes(m.payload)
            seq, ses, op, size, req, bc, _, ofs = struct.unpack("<HBBBBBBI", raw[:12])
            out.append((seq, op, req, size, bc, ofs, raw[12:12 + size]))
    return out


def test_param_pck_with_defaults_over_the_router_as_mavproxy_decodes_it(gcs, vehicle):
    vehicle.params.set("RTL_ALT", 1500)
    path = b"@PARAM/param.pck?withdefaults=1"
    _ftp(gcs, 1, OPEN, len(path), 0, path)
    (seq, op, req, _, _, _, data), = _replies(gcs.step())
    assert (seq, op, req) == (2, ACK, OPEN)
    size = struct.unpack("<I", data)[0]
    _ftp(gcs, 3, BURST, 239, 0)
    r = _replies(gcs.step(n=3))
    assert [x[0] for x in r] == list(range(4, 4 + len(r)))           # every packet numbered
    assert [x[5] for x in r] == [239 * i for i in range(len(r))] and r[-1][4] == 1   # short last: complete
    data = b"".join(x[6] for x in r)
    assert len(data) == size
    pdata = ftp_param_decode(data)
    assert pdata is not None and len(pdata.params) == len(vehicle.params)
    values = {n.decode(): v for n, v, _ in pdata.params}
    defaults = {n.decode(): v for n, v, _ in pdata.defaults}
    assert values["RTL_ALT"] == 1500 and defaults["RTL_ALT"] == 1000 and values["SYSID_THISMAV"] == 1
    assert data == pack_params(vehicle.params, with_defaults=True) and data[:2] == b"\x1c\x67"
    _ftp(gcs, r[-1][0] + 1, BURST, 239, size)
    (seq, op, _, _, _, _, err), = _replies(gcs.step())
    assert (seq, op, err) == (r[-1][0] + 2, NAK, bytes([6]))            # EOF, numbered as QGC expects
    _ftp(gcs, 20, OPEN, 8, 0, b"/nothing")
    assert _replies(gcs.step())[0][1:2] == (NAK,)


# ------------------------------------------------------------------------------ the service alone
A = ("peer-a", 255, 190)
B = ("peer-b", 250, 190)


def _req(seq, opcode, size=0, offset=0, payload=b"", session=0, sysid=255):
    from pymavlink.dialects.v20 import ardupilotmega as mav
    enc = mav.MAVLink(None, sysid, 190)
    hdr = struct.pack("<HBBBBBBI", seq, session, opcode, size, 0, 0, 0, offset)
    return as_received(enc.file_transfer_protocol_encode(0, 1, 1, list((hdr + payload).ljust(251, b"\x00"))),
                       sysid=sysid)


@pytest.fixture
def ftp(vehicle, outbox):
    return FtpServer(vehicle_files(vehicle.params), outbox)


def _send(ftp, client, wall, *args, **kw):
    ftp.on_message(_req(*args, sysid=client[1], **kw), client[0], wall, 0.0)


def _out(outbox):
    return [(p, r) for p, m in drained(outbox) for r in _replies([m])]


def _open(ftp, outbox, client, wall, path=b"@PARAM/param.pck", seq=1):
    _send(ftp, client, wall, seq, OPEN, len(path), 0, path)
    (peer, (_, op, _, _, _, _, data)), = _out(outbox)
    assert op == ACK and peer == client[0]
    return struct.unpack("<I", data)[0]


def test_a_one_byte_burst_is_paced_and_numbered(ftp, vehicle, outbox):
    size = _open(ftp, outbox, A, 0.0)
    _send(ftp, A, 0.0, 3, BURST, 1, 0)
    assert _out(outbox) == []                              # nothing at once: poll() sends
    wall, polls, got = 0.0, 0, []
    while ftp._burst is not None:
        wall += 0.001
        ftp.poll(wall, 0.0)
        out = _out(outbox)
        assert len(out) <= F.PER_POLL                      # bounded work per poll
        got += [r for _, r in out]
        polls += 1
    n = min(size, F.BURST_PACKETS)
    acks = got[:n]
    assert [r[0] for r in acks] == list(range(4, 4 + n))
    assert wall * F.RATE_HZ >= n - F.PER_POLL              # no faster than RATE_HZ a wall second
    assert all(r[1] == ACK and r[3] == 1 for r in acks) and all(r[4] == 0 for r in acks[:-1])
    assert b"".join(r[6] for r in acks) == pack_params(vehicle.params)[:n]
    if n < F.BURST_PACKETS:                                # 1-byte reads end on a boundary: EOF after
        assert got[n:] == [(4 + n, NAK, BURST, 1, 0, size, bytes([6]))]
    else:
        assert len(got) == n and acks[-1][4] == 1          # a burst's last packet: ask again


class _Blob:
    """A file of the served tree (what a directory of real files would hold)."""

    def __init__(self, data: bytes):
        self.data = data

    def size(self) -> int:
        return len(self.data)

    def open(self, query: str):
        return self.data


def test_a_file_ending_on_a_packet_boundary_ends_with_a_numbered_eof(outbox):
    ftp = FtpServer(FtpFiles(Directory({"logs": Directory({"a.bin": _Blob(bytes(range(200)) * 3)})})), outbox)
    assert _open(ftp, outbox, A, 0.0, b"/logs/a.bin") == 600
    _send(ftp, A, 0.0, 3, BURST, 200, 0)
    for i in range(1, 10):
        ftp.poll(i * 0.05, 0.0)
    got = [r for _, r in _out(outbox)]
    assert [(r[0], r[1], r[4], r[5]) for r in got] == [(4, ACK, 0, 0), (5, ACK, 0, 200), (6, ACK, 0, 400),
                                                       (7, NAK, 0, 600)]
    assert got[-1][6] == bytes([6]) and b"".join(r[6] for r in got[:3]) == bytes(range(200)) * 3
    _send(ftp, A, 1.0, 8, LIST, 5, 0, b"/logs")
    assert _out(outbox)[0][1][6] == b"Fa.bin\t600\x00"


def test_a_second_client_is_refused_while_the_session_is_in_use_never_taken_over(ftp, outbox):
    _open(ftp, outbox, A, 0.0)
    _send(ftp, B, 1.0, 1, OPEN, 16, 0, b"@PARAM/param.pck")
    _send(ftp, B, 1.0, 2, READ, 10, 0)
    _send(ftp, B, 1.0, 3, RESET)
    _send(ftp, B, 1.0, 4, TERM)
    out = _out(outbox)
    assert [(p, r[1], r[6]) for p, r in out] == [("peer-b", NAK, bytes([5])), ("peer-b", NAK, bytes([4])),
                                                 ("peer-b", ACK, b""), ("peer-b", ACK, b"")]
    _send(ftp, A, 2.0, 5, READ, 10, 0)
    (p, r), = _out(outbox)
    assert p == "peer-a" and r[1] == ACK and r[3] == 10       # A's session was not touched
    _send(ftp, B, 2.0 + F.SESSION_TIMEOUT_S + 0.1, 6, OPEN, 16, 0, b"@PARAM/param.pck")
    (p, r), = _out(outbox)
    assert p == "peer-b" and r[1] == ACK                      # idle that long: it may be taken
    _send(ftp, A, 6.0, 7, READ, 10, 0)
    assert _out(outbox)[0][1][1:2] == (NAK,)


def test_list_directory_crc_and_a_repeated_request(ftp, vehicle, outbox):
    _send(ftp, A, 0.0, 1, LIST, 1, 0, b"/")
    (_, r), = _out(outbox)
    assert r[1] == ACK and r[6] == b"D@PARAM\x00"
    _send(ftp, A, 0.0, 3, LIST, 6, 0, b"@PARAM")
    (_, r), = _out(outbox)
    size = len(pack_params(vehicle.params))
    assert r[6] == f"Fparam.pck\t{size}".encode() + b"\x00"
    _send(ftp, A, 0.0, 5, LIST, 6, 1, b"@PARAM")
    assert _out(outbox)[0][1][1] == NAK                       # past the last entry: EOF
    _send(ftp, A, 0.0, 7, CRC, 16, 0, b"@PARAM/param.pck")
    (_, r), = _out(outbox)
    data = pack_params(vehicle.params)
    assert struct.unpack("<I", r[6])[0] == zlib.crc32(data, 0xFFFFFFFF) ^ 0xFFFFFFFF   # ArduPilot's crc_crc32
    _send(ftp, A, 0.0, 7, CRC, 16, 0, b"@PARAM/param.pck")    # our reply was lost: the same again
    (_, again), = _out(outbox)
    assert again == r
    _send(ftp, A, 0.0, 9, LIST, 5, 0, b"/nope")
    assert _out(outbox)[0][1][6] == bytes([10])               # FileNotFound
    _send(ftp, A, 0.0, 11, 7, 4, 0, b"abcd")                  # WriteFile: read-only
    assert _out(outbox)[0][1][6] == bytes([7])


def test_reads_by_offset_need_the_clients_own_session(ftp, vehicle, outbox):
    _send(ftp, A, 0.0, 1, READ, 100, 0)                        # read before open
    (_, r), = _out(outbox)
    assert r[1] == NAK and r[6] == bytes([4])                  # InvalidSession
    _open(ftp, outbox, A, 0.0, seq=2)
    _send(ftp, A, 0.0, 4, READ, 100, 50, session=2)            # another session id of the same client
    _send(ftp, A, 0.0, 5, READ, 100, 50)
    _send(ftp, A, 0.0, 6, TERM)
    _send(ftp, A, 0.0, 8, READ, 100, 0)
    out = [r for _, r in _out(outbox)]
    whole = pack_params(vehicle.params)
    assert out[0][1] == NAK and out[0][6] == bytes([4])
    assert out[1][1] == ACK and out[1][5] == 50 and out[1][6] == whole[50:150]
    assert out[2][1] == ACK and out[3][1] == NAK and out[3][6] == bytes([4])   # closed


def test_param_pck_options(vehicle):
    files = vehicle_files(vehicle.params)
    part = files.open("/@PARAM/param.pck?start=2&count=3")
    assert struct.unpack("<HHH", part[:6]) == (0x671B, 3, len(vehicle.params))
    with pytest.raises(Exception):
        files.open("@PARAM/param.pck?withdefaults=2")
    with pytest.raises(Exception):
        files.open("@PARAM/param.pck?bogus=1")
