"""The read-only MAVLink FTP server: @PARAM/param.pck as MAVProxy decodes it, NAKs for everything else."""
from __future__ import annotations

import struct

from MAVProxy.modules.lib.param_ftp import ftp_param_decode

from conftest import as_received, drained
from gcs_bridge.ftp import FtpServer, pack_params


def _ftp(gcs, seq, opcode, size=0, offset=0, payload=b"", session=0):
    hdr = struct.pack("<HBBBBBBI", seq, session, opcode, size, 0, 0, 0, offset)
    data = (hdr + payload).ljust(251, b"\x00")
    gcs.send(gcs.mav.file_transfer_protocol_encode(0, 1, 1, list(data)))


def _ftp_replies(msgs):
    out = []
    for m in msgs:
        if m.get_type() == "FILE_TRANSFER_PROTOCOL":
            raw = bytes(m.payload)
            seq, ses, op, size, req, bc, _, ofs = struct.unpack("<HBBBBBBI", raw[:12])
            out.append((op, req, size, bc, ofs, raw[12:12 + size]))
    return out


def test_ftp_param_pck_roundtrip(gcs, vehicle):
    _ftp(gcs, 1, 4, len(b"@PARAM/param.pck?withdefaults=1"), 0, b"@PARAM/param.pck?withdefaults=1")
    r = _ftp_replies(gcs.step())
    assert r[0][0] == 128 and r[0][1] == 4
    size = struct.unpack("<I", r[0][5][:4])[0]
    _ftp(gcs, 2, 15, 239, 0)
    r = _ftp_replies(gcs.step())
    data = b"".join(x[5] for x in r if x[0] == 128)
    assert len(data) == size and r[-1][3] == 1
    pdata = ftp_param_decode(data)
    assert pdata is not None and len(pdata.params) == len(vehicle.params)
    values = {n.decode(): v for n, v, _ in pdata.params}
    assert values["RTL_ALT"] == 1000 and values["SYSID_THISMAV"] == 1
    assert data == pack_params(vehicle.params)
    _ftp(gcs, 3, 15, 239, size)
    r = _ftp_replies(gcs.step())
    assert r[0][0] == 129 and r[0][5][0] == 6  # EOF
    _ftp(gcs, 4, 4, 8, 0, b"/nothing")
    r = _ftp_replies(gcs.step())
    assert r[0][0] == 129 and r[0][5][0] == 10  # file not found
    _ftp(gcs, 5, 3, 1, 0, b"/")
    assert _ftp_replies(gcs.step())[0][0] == 129


# ------------------------------------------------------------------------------ the service alone
def _req(gcs_enc, seq, opcode, size=0, offset=0, payload=b"", session=0, network=0):
    hdr = struct.pack("<HBBBBBBI", seq, session, opcode, size, 0, 0, 0, offset)
    return as_received(gcs_enc.file_transfer_protocol_encode(network, 1, 1, list((hdr + payload).ljust(251, b"\x00"))))


def test_read_by_offset_and_sessions(vehicle, outbox, gcs_enc):
    ftp = FtpServer(vehicle.params, outbox)
    ftp.on_message(_req(gcs_enc, 1, 5, 100, 0, session=0), "gcs", 0.0, 0.0)     # read before open
    ftp.on_message(_req(gcs_enc, 2, 4, 16, 0, b"@PARAM/param.pck", session=3), "gcs", 0.0, 0.0)
    ftp.on_message(_req(gcs_enc, 3, 5, 100, 0, session=2), "gcs", 0.0, 0.0)     # another session
    ftp.on_message(_req(gcs_enc, 4, 5, 100, 50, session=3), "gcs", 0.0, 0.0)
    ftp.on_message(_req(gcs_enc, 5, 1, session=3), "gcs", 0.0, 0.0)             # terminate
    ftp.on_message(_req(gcs_enc, 6, 5, 100, 0, session=3), "gcs", 0.0, 0.0)
    r = _ftp_replies([m for _, m in drained(outbox)])
    whole = pack_params(vehicle.params)
    assert [(op, err) for op, _, _, _, _, err in r[:1]] == [(129, bytes([4]))]  # NAK InvalidSession
    assert r[1][0] == 128 and struct.unpack("<I", r[1][5])[0] == len(whole)
    assert r[2][0] == 129 and r[2][5] == bytes([4])
    assert r[3][0] == 128 and r[3][4] == 50 and r[3][5] == whole[50:150]
    assert r[4][0] == 128 and r[5][0] == 129 and r[5][5] == bytes([4])          # closed
