"""The log download as ArduPilot serves it (issue 27, part 2), on real log files: LOG_REQUEST_LIST ->
LOG_ENTRY, LOG_REQUEST_DATA -> LOG_DATA (90-byte packets, any offset, the ends clients look for),
LOG_REQUEST_END, LOG_ERASE; one transfer owned by one peer, refused while armed, paced by the link; the
same files over MAVLink FTP under /APM/LOGS. Through the router, then the service alone with the wall
clock fired by hand."""
from __future__ import annotations

import os
import struct
import zlib

import pytest
from conftest import MemGcs, as_received, drained
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import log_server as L
from gcs_bridge.core import MavlinkCore
from gcs_bridge.dataflash.store import FileView, LogStore
from gcs_bridge.ftp import FtpServer
from gcs_bridge.ftp_files import vehicle_files
from gcs_bridge.log_server import LogServer

A, B = "peer-a", "peer-b"


def _logs(folder, *sizes, seed=1):
    """A log folder holding logs of these sizes (random bytes), as the writer leaves them."""
    store = LogStore(folder)
    rnd = __import__("random").Random(seed)
    for size in sizes:
        _, path, f = store.new_log()
        f.write(bytes(rnd.getrandbits(8) for _ in range(size)))
        f.close()
        store.closed(path)
    return store


def _file(store, number) -> bytes:
    return store.path(number).read_bytes()


@pytest.fixture
def store(tmp_path):
    return _logs(tmp_path / "logs", 1000, 2 * 90 * 7, 12345)


# ------------------------------------------------------------------------------ through the router
@pytest.fixture
def lgcs(vehicle, store):
    return MemGcs(MavlinkCore(vehicle, sysid=1, origin=vehicle.origin, logs=store), vehicle)


def _of(msgs, type_):
    return [m for m in msgs if m.get_type() == type_]


def test_the_list_is_ardupilots_and_a_log_downloads_byte_identical_as_mavproxy_asks(lgcs, store):
    lgcs.send(lgcs.mav.log_request_list_encode(1, 1, 0, 0xFFFF))          # MAVProxy's `log list`
    entries = _of(lgcs.step(n=3), "LOG_ENTRY")
    files = store.entries()
    assert [(e.id, e.num_logs, e.last_log_num, e.size, e.time_utc) for e in entries] == \
        [(f.id, 3, 3, f.size, f.time_utc) for f in files] == \
        [(i, 3, 3, os.stat(store.path(i)).st_size, int(os.stat(store.path(i)).st_mtime)) for i in (1, 2, 3)]
    lgcs.send(lgcs.mav.log_request_data_encode(1, 1, 3, 0, 0xFFFFFFFF))    # `log download 3`
    data = _of(lgcs.step(n=20), "LOG_DATA")
    assert [m.ofs for m in data] == list(range(0, 12345, 90))               # every packet, in order, once
    assert all(m.id == 3 for m in data) and [m.count for m in data] == [90] * 137 + [15]  # short last: the end
    assert b"".join(bytes(m.data[:m.count]) for m in data) == _file(store, 3)
    # a list of one log, then MAVProxy's "count 0 at the end" probe of a log ending on a packet boundary
    lgcs.send(lgcs.mav.log_request_list_encode(1, 1, 2, 2))
    assert [(e.id, e.num_logs, e.last_log_num) for e in _of(lgcs.step(), "LOG_ENTRY")] == [(2, 3, 2)]
    lgcs.send(lgcs.mav.log_request_data_encode(1, 1, 2, 0, 0xFFFFFFFF))
    data = _of(lgcs.step(n=5), "LOG_DATA")
    assert [m.count for m in data] == [90] * 14 and data[-1].ofs == 1170        # full last packet, no more
    lgcs.send(lgcs.mav.log_request_data_encode(1, 1, 2, 1260, 0xFFFFFFFF))
    (m,) = _of(lgcs.step(n=2), "LOG_DATA")
    assert (m.id, m.ofs, m.count) == (2, 1260, 0)


def test_no_logs_is_one_entry_with_id_0_and_refusals_name_their_reason(vehicle, tmp_path):
    gcs = MemGcs(MavlinkCore(vehicle, sysid=1, origin=vehicle.origin, logs=LogStore(tmp_path / "none")), vehicle)
    gcs.send(gcs.mav.log_request_list_encode(1, 1, 0, 0xFFFF))
    (e,) = _of(gcs.step(n=3), "LOG_ENTRY")
    assert (e.id, e.num_logs, e.last_log_num, e.size) == (0, 0, 0, 0)   # MAVProxy: "No logs"
    gcs.send(gcs.mav.log_request_data_encode(1, 1, 1, 0, 0xFFFFFFFF))
    assert _of(gcs.step(n=3), "LOG_DATA") == [] and gcs.texts()[-1] == "Log download refused: no log 1 (0 logs)"
    _logs(tmp_path / "none", 10)
    gcs.send(gcs.mav.log_request_list_encode(1, 1, 5, 9))
    assert _of(gcs.step(n=3), "LOG_ENTRY") == []
    assert gcs.texts()[-1] == "Log list refused: no log in 5..9 (1 logs, ids 1..1)"
    gcs.send(gcs.mav.log_request_data_encode(1, 1, 4, 0, 90))
    gcs.step()
    assert gcs.texts()[-1] == "Log download refused: no log 4 (1 logs, ids 1..1)"


# ------------------------------------------------------------------------------ the service alone
@pytest.fixture
def server(store, outbox, snapshot):
    return LogServer(store, outbox, snapshot)


def _req(server, peer, wall, kind, *args):
    enc = mav.MAVLink(None, 255, 190)
    msg = as_received(getattr(enc, f"log_{kind}_encode")(1, 1, *args))
    getattr(server, {"request_list": "on_request_list", "request_data": "on_request_data",
                     "request_end": "on_request_end", "erase": "on_erase"}[kind])(msg, peer, wall, 0.0)


def _sent(outbox, type_="LOG_DATA"):
    return [(p, m) for p, m in drained(outbox) if m.get_type() in (type_, "STATUSTEXT")]


def _texts(out):
    return [m.text for _, m in out if m.get_type() == "STATUSTEXT"]


def _run(server, outbox, wall, until=lambda s: s._job is None, dt=0.001, limit=10000):
    """Poll every ``dt`` wall s while the transfer runs; the frames each poll sent."""
    polls = []
    for _ in range(limit):
        if until(server):
            break
        wall += dt
        server.poll(wall, 0.0)
        polls.append([m for p, m in drained(outbox)])
    return wall, polls


def _bytes(msgs):
    return b"".join(bytes(m.data[:m.count]) for m in msgs if m.get_type() == "LOG_DATA")


def test_a_download_is_paced_per_poll_and_per_wall_second(server, outbox, store):
    _req(server, A, 0.0, "request_data", 3, 0, 0xFFFFFFFF)
    assert drained(outbox) == []                           # nothing at once: poll() sends
    wall, polls = _run(server, outbox, 0.0)
    assert max(len(p) for p in polls) <= L.PER_POLL        # bounded work per poll
    n = sum(len(p) for p in polls)
    assert n == 138 and wall * L.RATE_HZ >= n - L.PER_POLL  # no faster than RATE_HZ a wall second
    assert _bytes(m for p in polls for m in p) == _file(store, 3)
    assert server.next_due() == (float("inf"), float("inf"))
    # while it runs the server asks to be polled soon, at most MAX_WAIT_S later
    _req(server, A, wall, "request_data", 3, 0, 0xFFFFFFFF)
    server.poll(wall + 1e-4, 0.0)
    assert wall < server.next_due()[1] <= wall + 0.021


def test_any_offset_resumes_and_the_owners_gap_requests_queue_as_mavproxy_sends_them(server, outbox, store,
                                                                                      snapshot, tmp_path):
    _req(server, A, 0.0, "request_data", 3, 0, 0xFFFFFFFF)
    server.poll(0.001, 0.0)                                # the first poll's packets
    drained(outbox)
    # a resumed download: 10 packets from offset 900, then the end of that range (count reached)
    server._end()
    _req(server, A, 1.0, "request_data", 3, 900, 900)
    _, polls = _run(server, outbox, 1.0)
    msgs = [m for p in polls for m in p]
    assert [m.ofs for m in msgs] == list(range(900, 1800, 90)) and _bytes(msgs) == _file(store, 3)[900:1800]
    # MAVProxy's handle_log_data_missing: after a download that lost packets, up to 20 gap requests in
    # a row; all served in order, none dropped (ArduPilot serves the first and drops the rest)
    gaps = [(k * 450, 180) for k in range(1, 11)]
    for ofs, count in gaps:
        _req(server, A, 2.0, "request_data", 3, ofs, count)
    _, polls = _run(server, outbox, 2.0)
    msgs = [m for p in polls for m in p]
    assert [m.ofs for m in msgs] == [o + k for o, _ in gaps for k in (0, 90)]
    assert all(bytes(m.data[:m.count]) == _file(store, 3)[m.ofs:m.ofs + m.count] for m in msgs)
    # while a range runs (a log longer than a poll sends), a request it still covers is not sent twice;
    # one behind it is queued
    big = _logs(tmp_path / "big", 30000)
    server = LogServer(big, outbox, snapshot)
    _req(server, A, 3.0, "request_data", 1, 0, 0xFFFFFFFF)
    server.poll(3.001, 0.0)
    at = server._job.offset
    assert [m.ofs for _, m in drained(outbox)] == list(range(0, at, 90)) and at == 90 * L.PER_POLL
    _req(server, A, 3.001, "request_data", 1, at + 900, 180)        # ahead: covered
    _req(server, A, 3.001, "request_data", 1, 90, 90)               # behind: queued
    _, polls = _run(server, outbox, 3.001)
    ofs = [m.ofs for p in polls for m in p]
    assert ofs == list(range(at, 30000, 90)) + [90]


def test_one_transfer_owned_by_one_peer_another_is_told_and_cannot_end_it(server, outbox, store):
    _req(server, A, 0.0, "request_data", 1, 0, 0xFFFFFFFF)
    _req(server, B, 0.0, "request_data", 2, 0, 0xFFFFFFFF)
    _req(server, B, 0.0, "request_list", 0, 0xFFFF)
    _req(server, B, 0.0, "request_end")                    # MAVSDK sends one when it starts
    out = _sent(outbox)
    assert [(p, m.text) for p, m in out] == [(B, "Log download in progress")]   # said once (repeats held back)
    _, polls = _run(server, outbox, 0.0)
    msgs = [m for p in polls for m in p]
    assert {m.id for m in msgs} == {1} and _bytes(msgs) == _file(store, 1)      # A's download went on
    # the owner's LOG_REQUEST_END ends it at once; then the other peer may start
    _req(server, A, 1.0, "request_data", 1, 0, 0xFFFFFFFF)
    server.poll(1.001, 0.0)
    drained(outbox)
    _req(server, A, 1.001, "request_end")
    server.poll(1.002, 0.0)
    assert drained(outbox) == [] and server._job is None
    _req(server, B, 1.1, "request_list", 0, 0xFFFF)
    _run(server, outbox, 1.1)
    # a request of another log from the owner replaces its transfer
    _req(server, A, 2.0, "request_data", 1, 0, 0xFFFFFFFF)
    _req(server, A, 2.0, "request_data", 2, 90, 180)
    _, polls = _run(server, outbox, 2.0)
    assert [(m.id, m.ofs) for p in polls for m in p] == [(2, 90), (2, 180)]


def test_armed_requests_are_refused_once_and_a_running_transfer_pauses(server, outbox, vehicle, snapshot, store):
    _req(server, A, 0.0, "request_data", 3, 0, 0xFFFFFFFF)
    server.poll(0.001, 0.0)
    first = [m for _, m in drained(outbox)]
    vehicle.armed = True
    snapshot.invalidate()
    for kind, args in (("request_list", (0, 0xFFFF)), ("request_data", (1, 0, 90)), ("erase", ()),
                       ("request_end", ())):
        _req(server, A, 0.01, kind, *args)
    assert [m.text for _, m in drained(outbox)] == ["Disarm for log download"]     # ArduPilot's, once
    assert server._job is not None and len(store.entries()) == 3                  # not ended, nothing erased
    for k in range(2, 50):
        server.poll(0.001 * k, 0.0)
    assert drained(outbox) == []                                                   # paused
    assert server.next_due()[1] == pytest.approx(0.001 + L.STALL_S)
    vehicle.armed = False
    snapshot.invalidate()
    _, polls = _run(server, outbox, 0.05)
    assert _bytes(first + [m for p in polls for m in p]) == _file(store, 3)       # resumed where it was


def test_a_transfer_that_cannot_send_is_dropped_and_another_peer_may_start(server, outbox, store):
    outbox.space_of = lambda peer: 100.0 if peer == A else float("inf")   # A's TCP queue is full
    _req(server, A, 0.0, "request_data", 3, 0, 0xFFFFFFFF)
    wall = 0.0
    while server._job is not None and wall < 2 * L.STALL_S:
        wall += 0.05
        server.poll(wall, 0.0)
    out = _sent(outbox)
    assert [(p, m.get_type()) for p, m in out] == [(A, "STATUSTEXT")] and wall == pytest.approx(L.STALL_S, abs=0.06)
    assert _texts(out) == [f"Log download ended: nothing sent for {L.STALL_S:g} s"]
    _req(server, B, wall, "request_data", 1, 0, 0xFFFFFFFF)
    _, polls = _run(server, outbox, wall)
    assert _bytes(m for p in polls for m in p) == _file(store, 1)


def test_erase_keeps_the_log_being_written_and_ends_a_transfer(server, outbox, store):
    n, path, f = store.new_log()                            # log 4 is being written
    f.write(b"live")
    f.flush()
    _req(server, A, 0.0, "request_data", 1, 0, 0xFFFFFFFF)
    _req(server, A, 0.0, "erase")
    assert _texts(_sent(outbox)) == ["Logs erased: 3 (the log being written kept)"]
    assert server._job is None and [e.number for e in store.entries()] == [4]
    f.close()
    store.closed(path)


# ------------------------------------------------------------------------------ FTP /APM/LOGS
OPEN, BURST, LIST, CRC, ACK, NAK = 4, 15, 3, 14, 128, 129


def _ftp(ftp, outbox, wall, seq, opcode, size=0, offset=0, payload=b""):
    enc = mav.MAVLink(None, 255, 190)
    hdr = struct.pack("<HBBBBBBI", seq, 0, opcode, size, 0, 0, 0, offset)
    ftp.on_message(as_received(enc.file_transfer_protocol_encode(0, 1, 1, list((hdr + payload).ljust(251, b"\0")))),
                   A, wall, 0.0)
    out = []
    for _, m in drained(outbox):
        raw = bytes(m.payload)
        s, _, op, n, req, bc, _, ofs = struct.unpack("<HBBBBBBI", raw[:12])
        out.append((op, raw[12:12 + n], bc, ofs))
    return out


def test_the_logs_over_ftp_under_apm_logs_as_qgc_lists_and_reads_them(vehicle, store, outbox):
    ftp = FtpServer(vehicle_files(vehicle.params, store), outbox)
    assert _ftp(ftp, outbox, 0.0, 1, LIST, 1, 0, b"/") == [(ACK, b"D@PARAM\0DAPM\0", 0, 0)]
    assert _ftp(ftp, outbox, 0.0, 3, LIST, 9, 0, b"@MAV_LOG")[0][:2] == (NAK, bytes([10]))   # QGC's first try
    (op, listing, _, _), = _ftp(ftp, outbox, 0.0, 5, LIST, 9, 0, b"/APM/LOGS")               # ... its fallback
    sizes = {n: os.stat(store.path(n)).st_size for n in (1, 2, 3)}
    assert op == ACK and listing.split(b"\0")[:-1] == \
        [f"F{store.path(n).name}\t{sizes[n]}".encode() for n in (1, 2, 3)] + [b"FLASTLOG.TXT\t3"]
    path = b"/APM/LOGS/00000003.BIN"
    (op, size, _, _), = _ftp(ftp, outbox, 0.0, 7, OPEN, len(path), 0, path)
    assert op == ACK and struct.unpack("<I", size)[0] == sizes[3]
    _ftp(ftp, outbox, 0.0, 9, BURST, 239, 0)
    data = b""
    for k in range(1, 100):
        ftp.poll(0.01 * k, 0.0)
        data += b"".join(d for op, d, _, _ in (_r for _r in _drain_ftp(outbox)) if op == ACK)
    assert data == _file(store, 3)
    (op, crc, _, _), = _ftp(ftp, outbox, 2.0, 200, CRC, len(path), 0, path)
    assert op == ACK and struct.unpack("<I", crc)[0] == zlib.crc32(_file(store, 3), 0xFFFFFFFF) ^ 0xFFFFFFFF


def _drain_ftp(outbox):
    for _, m in drained(outbox):
        raw = bytes(m.payload)
        _, _, op, n, _, bc, _, ofs = struct.unpack("<HBBBBBBI", raw[:12])
        yield op, raw[12:12 + n], bc, ofs


def test_a_file_view_reads_as_it_was_opened_and_never_faults_when_the_file_shrinks(tmp_path):
    p = tmp_path / "00000001.BIN"
    p.write_bytes(bytes(range(200)))
    with FileView(p) as v:
        assert len(v) == 200 and v[10:15] == bytes(range(10, 15)) and v[190:400] == bytes(range(190, 200))
        p.write_bytes(b"short")                            # the writer reuses the number (a wrap), truncating
        assert len(v) == 200 and v[0:10] == b"short" and v[100:150] == b""      # short reads, no SIGBUS
    assert v[0:10] == b""                                  # closed
