"""The log download (issue 27, part 2) with the clients that use it, against `slung-sitl run` in its
own process over real UDP, after a real flight whose log is on disk (``STATE_DIR/logs``):

* QGroundControl's Onboard Logs page (:class:`qgc.QgcLogDownload`, its LogDownloadController): the list,
  a ~1 MB log chunk by chunk, byte-identical, within a couple of seconds, while the heartbeats keep
  their 1 s spacing, GLOBAL_POSITION_INT its 5 Hz and a command is answered at once; with packets lost
  on the way, the gaps asked again;
* MAVProxy's ``log list`` / ``log download 1`` (its own module, typed into its console), over UDP and
  TCP, its ``ftp get`` of ``/APM/LOGS/00000001.BIN`` and ``log erase``; QGC's FTP log page
  (``@MAV_LOG``, then ``/APM/LOGS``); a slow TCP client whose heartbeats keep their spacing;
* MAVSDK-Python's ``examples/logfile_download.py`` unchanged (from a checkout: ``third_party.script``;
  its fixed ports, UDP 14540 and gRPC 50051), and our own MAVSDK-Python client of ``log_files`` (CI has
  no checkout).

Every downloaded file is compared with the one on disk byte for byte.
"""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import third_party
from gcs_view import GcsView
from pymavlink import DFReader
from pymavlink.dialects.v20 import ardupilotmega as mav
from qgc import QgcFtp, QgcLogDownload

from slung_sitl.testing import free_port
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available
from slung_sitl.testing.vehicle import SitlVehicle

RUN = Path(__file__).resolve().parents[1] / "third_party" / "run.py"   # (--mavsdk-grpc: import mavsdk = mavsdk_grpc)
CLIENT = Path(__file__).resolve().parent / "clients" / "mavsdk_logfiles_client.py"
MAVSDK_UDP = 14540                              # the example's fixed port (its mavsdk_server: gRPC 50051)
HOVER_S = 150.0                               # s of simulated hover: a log of about 1 MB


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A vehicle at real time (also sending to the MAVSDK example's port 14540) after one flight: take-off,
    a hop, a hover, land; its log, 00000001.BIN, on disk."""
    state = tmp_path_factory.mktemp("logdl")
    v = SitlVehicle(state, speedup=1, tcp=True, args=["--out", f"udp:127.0.0.1:{MAVSDK_UDP}"]).start()
    try:
        c = v.mavlink()
        c.set_param("SIM_SPEEDUP", 50)              # the flight fast, the downloads at real time
        c.takeoff(4.0)
        c.fly_to(10.0, 5.0, 4.0, timeout=60.0)
        c.sleep(HOVER_S)
        c.set_mode("LAND")
        c.wait_landed(timeout=120.0)
        c.set_param("SIM_SPEEDUP", 1)
        c.drain()
        yield v
    finally:
        v.stop()


def _on_disk(v, number: int = 1) -> bytes:
    return (v.state_dir / "logs" / f"{number:08d}.BIN").read_bytes()


def _file_when_closed(path: Path, want: bytes, timeout: float = 10.0) -> bytes:
    """The bytes at ``path`` once they are ``want`` (or after ``timeout`` s of wall time: what is there)."""
    end = time.monotonic() + timeout
    while True:
        got = path.read_bytes()
        if got == want or time.monotonic() > end:
            return got
        time.sleep(0.1)


def _dfreader_reads(path) -> dict:
    """Message counts of the log at ``path`` as pymavlink's DFReader reads it (MAVExplorer's reader)."""
    r = DFReader.DFReader_binary(str(path))
    counts: dict = {}
    while (m := r.recv_msg()) is not None:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    return counts


def test_qgc_downloads_the_log_within_2s_while_heartbeats_telemetry_and_commands_keep_their_pace(flown, tmp_path):
    disk = _on_disk(flown)
    assert len(disk) > 900_000, len(disk)                       # (the flight's log is about a megabyte)
    with GcsView(flown.port) as view:
        view.wait_vehicle()
        qgc = QgcLogDownload(view)
        entries = qgc.entries()
        assert [(e.id, e.num_logs, e.size) for e in entries.values()] == [(1, 1, len(disk))]
        assert abs(entries[1].time_utc - (flown.state_dir / "logs" / "00000001.BIN").stat().st_mtime) <= 1
        time.sleep(1.5)
        t0 = time.monotonic()
        took, acks = [], []
        for _ in range(3):                                      # three downloads: a window long enough
            a = time.monotonic()                                # to measure the telemetry's rate
            # a command in the middle of it, answered as at any time
            n, sent = len(view.acks), time.monotonic()             # (before: its ACK may come within 1 ms)
            view.send(view.mav.command_long_encode(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))   # AUTOPILOT_VERSION
            data = qgc.download(1, len(disk))
            took.append(time.monotonic() - a)
            assert data == disk                                 # byte-identical
            ack = next((t for t, m in view.acks[n:] if m.command == 512), None)
            acks.append(None if ack is None else ack - sent)
        t1 = time.monotonic()
        figures = view.link_ok(t0, t1, "during the log downloads")   # heartbeat gaps <= 1.5 s, 5 Hz GPI
        gaps = [b - a for a, b in zip(view.heartbeats, view.heartbeats[1:]) if t0 <= a and b <= t1]
    print(f"QGC-style download of {len(disk)} bytes: {', '.join(f'{t:.2f}' for t in took)} s "
          f"({len(disk) / min(took) / 1e3:.0f} kB/s), {qgc.requests} requests; heartbeat gaps "
          f"{min(gaps):.3f}..{max(gaps):.3f} s; {figures}; command answered in "
          f"{', '.join(f'{a * 1e3:.0f} ms' for a in acks if a is not None)}")
    assert all(a is not None and a < 0.5 for a in acks), acks
    assert min(took) <= 2.0 * len(disk) / 1e6, took    # <= 2 s a megabyte (paced at 10,000 LOG_DATA/s: 1.1 s)


def test_lost_packets_are_asked_again_as_qgc_does_and_the_log_still_arrives_whole(flown):
    disk = _on_disk(flown)
    with GcsView(flown.port) as view:
        view.wait_vehicle()
        qgc = QgcLogDownload(view, drop=lambda ofs: (ofs // 90) % 97 == 13)    # ~1 % lost, each once
        data = qgc.download(1, len(disk))
    assert data == disk and len(qgc._dropped) > 50 and qgc.requests > len(disk) // (512 * 90) + 10, \
        (len(qgc._dropped), qgc.requests)


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy is not installed beside this interpreter")
def test_mavproxy_log_list_download_and_ftp_get(flown, tmp_path):
    disk = _on_disk(flown)
    with MavproxyConsole(flown.url, tmp_path) as mp:
        mp.expect("Received", 60)                                # its parameters (over FTP): connected
        mp.send("log list")
        line = mp.expect("Log 1 ", 20)
        assert f"numLogs 1 lastLog 1 size {len(disk)}" in line, line
        mp.send("log download 1")
        done = mp.expect("Finished downloading log1.bin", 120)
        assert (tmp_path / "log1.bin").read_bytes() == disk, done
        mp.send("ftp list /APM/LOGS")
        line = mp.expect("00000001.BIN", 20)
        assert int(line.split()[-1]) == len(disk), line
        mp.send(f"ftp get /APM/LOGS/00000001.BIN {tmp_path / 'ftp.bin'}")
        wrote = mp.expect("Wrote", 120)
        # (MAVProxy's ftp module prints "Wrote" before it closes the file: its last buffered bytes follow)
        got = _file_when_closed(tmp_path / "ftp.bin", disk)
        assert got == disk, wrote
    print(done.strip(), "|", wrote.strip())
    counts = _dfreader_reads(tmp_path / "log1.bin")
    assert counts["ATT"] > 1000 and counts["GPS"] > 500 and counts["MODE"] >= 2, counts
    # and pymavlink's mavlogdump.py reads the downloaded file with no error, every ATT and MODE
    out = subprocess.run([sys.executable, str(Path(sys.executable).with_name("mavlogdump.py")), "--types",
                          "ATT,GPS,MODE", str(tmp_path / "log1.bin")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "bad header" not in out.stderr and "Skipped" not in out.stderr, out.stderr
    lines = out.stdout.splitlines()
    assert sum(" ATT " in x for x in lines) == counts["ATT"] and sum(" MODE " in x for x in lines) == counts["MODE"]


def test_qgc_ftp_log_page_lists_apm_logs_and_downloads_the_log(flown):
    disk = _on_disk(flown)
    with GcsView(flown.port) as view:
        view.wait_vehicle()
        view.keep |= {"FILE_TRANSFER_PROTOCOL"}
        ftp = QgcFtp(view)
        assert ftp.list_directory(b"@MAV_LOG") == 10             # FileNotFound: QGC falls back to ...
        listing = ftp.list_directory(b"/APM/LOGS")
        assert listing == [f"F00000001.BIN\t{len(disk)}".encode(), b"FLASTLOG.TXT\t3"], listing
        t0 = time.monotonic()
        data = ftp.download(b"/APM/LOGS/00000001.BIN")
        took = time.monotonic() - t0
    assert data == disk
    print(f"QGC-style FTP download of /APM/LOGS/00000001.BIN ({len(disk)} bytes) in {took:.2f} s")
    assert took < 6.0, took


def _mavsdk_server():
    pytest.importorskip("mavsdk_grpc")
    import mavsdk_grpc
    return Path(mavsdk_grpc.__file__).parent / "bin" / "mavsdk_server"


def test_mavsdk_pythons_logfile_download_example_runs_unchanged(flown, tmp_path):
    _mavsdk_server()
    example = third_party.script("mavsdk", "logfile_download.py")
    third_party.need_mavsdk_example_ports()
    r = subprocess.run([sys.executable, str(RUN), "--mavsdk-grpc", str(example)], capture_output=True, text=True,
                       timeout=180, cwd=tmp_path)
    out = r.stdout + r.stderr
    files = sorted(tmp_path.glob("log-*.ulog"))
    # (its last progress line is MAVSDK's last progress event: 99 % or 100 %, as the stream's timing has it;
    # the file itself is the measure)
    assert r.returncode == 0 and "Downloading: log 1 from " in out and " %" in out, out[-3000:]
    assert len(files) == 1 and files[0].read_bytes() == _on_disk(flown), (files, out[-2000:])


def test_our_mavsdk_python_log_files_client(flown, tmp_path):
    """The same calls from our own client on ports of its own (what CI runs without a checkout)."""
    _mavsdk_server()
    r = subprocess.run([sys.executable, str(CLIENT), str(flown.port), str(free_port(socket.SOCK_STREAM)),
                        str(tmp_path)], capture_output=True, text=True, timeout=180)
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "DONE" in out, out[-3000:]
    disk = _on_disk(flown)
    assert f"ENTRY 1 {len(disk)}" in out and (tmp_path / "log-1.bin").read_bytes() == disk, out[-2000:]


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy is not installed beside this interpreter")
def test_mavproxy_over_tcp_downloads_the_log_in_one_pass_paced_by_its_socket(flown, tmp_path):
    """Over TCP nothing is lost: the download goes at the pace MAVProxy reads (the link's room)."""
    disk = _on_disk(flown)
    with MavproxyConsole(flown.tcp_url, tmp_path) as mp:
        mp.expect("Received", 60)
        mp.send("log list")
        mp.expect("Log 1 ", 20)
        mp.send("log download 1")
        done = mp.expect("Finished downloading log1.bin", 120)
    assert (tmp_path / "log1.bin").read_bytes() == disk, done
    assert "0 retries" in done, done
    print(done.strip())


def test_a_slow_tcp_client_downloads_the_log_and_its_heartbeats_keep_their_spacing(flown):
    """A GCS over TCP that reads 200 kB/s (MAVProxy's pace): the download waits for its socket, and the
    heartbeat never queues behind more than a little of the log (before: behind up to 1 MB, 5.5 s)."""
    disk = _on_disk(flown)
    rate = 200e3
    s = socket.create_connection(("127.0.0.1", flown.tcp_port))
    enc, parser = mav.MAVLink(None, 255, 190), mav.MAVLink(None)
    parser.robust_parsing = True
    try:
        s.sendall(enc.heartbeat_encode(6, 8, 0, 0, 0).pack(enc))
        s.sendall(enc.log_request_data_encode(1, 1, 1, 0, 0xFFFFFFFF).pack(enc))
        beats, got, nread, t0, beat = [], {}, 0, time.monotonic(), 0.0
        while sum(map(len, got.values())) < len(disk):
            now = time.monotonic()
            assert now - t0 < 120, f"{sum(map(len, got.values()))} of {len(disk)} bytes in 120 s"
            if now - beat >= 1.0:
                s.sendall(enc.heartbeat_encode(6, 8, 0, 0, 0).pack(enc))
                beat = now
            allowed = int(rate * (now - t0)) - nread
            if allowed < 1024:
                time.sleep(0.005)
                continue
            data = s.recv(min(allowed, 65536))
            nread += len(data)
            for m in parser.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == (1, 1):
                    beats.append(time.monotonic())
                elif m.get_type() == "LOG_DATA" and m.id == 1:
                    got[m.ofs] = bytes(m.data[:m.count])
        took = time.monotonic() - t0
    finally:
        s.close()
    assert b"".join(got[k] for k in sorted(got)) == disk
    gaps = [b - a for a, b in zip(beats, beats[1:])]
    print(f"TCP client reading {rate / 1e3:.0f} kB/s: {len(disk)} bytes in {took:.1f} s, {len(beats)} heartbeats, "
          f"gaps {min(gaps):.2f}..{max(gaps):.2f} s")
    assert len(beats) >= took - 2 and max(gaps) <= 1.5, gaps


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy is not installed beside this interpreter")
def test_mavproxy_log_erase_empties_the_folder_and_the_list_says_no_logs(flown, tmp_path):
    """(Last in this module: it erases the flight's log the tests above download.)"""
    logs = flown.state_dir / "logs"
    assert (logs / "00000001.BIN").exists()
    with MavproxyConsole(flown.url, tmp_path) as mp:
        mp.expect("Received", 60)
        mp.send("log erase")
        said = mp.expect("Logs erased", 20)
        assert "Logs erased: 1" in said, said
        mp.send("log list")
        mp.expect("No logs", 20)
    assert sorted(p.name for p in logs.iterdir()) == [], list(logs.iterdir())
