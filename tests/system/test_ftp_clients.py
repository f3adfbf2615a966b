"""MAVLink FTP with the clients that use it (issue 24, part 4), against `slung-sitl run` in its own
process over real UDP:

* a parameter download as QGroundControl's FTPManager makes it (``src/Vehicle/FTPManager.cc``,
  :class:`qgc.QgcFtp`): OpenFileRO ``@PARAM/param.pck?withdefaults=1``, BurstReadFile, its sequence checks (a packet numbered
  below the one expected is dropped, a burst must end with burst_complete or a NAK EOF numbered as
  expected), ResetSessions; ParameterManager's check that the file holds every parameter. Before:
  every packet of a burst had the same number, QGC dropped all but the first, retried and fell back to
  PARAM_REQUEST_LIST (~18 s for 142 parameters). Now well under 2 s;
* MAVProxy's ``ftp list`` (its own module, typed into its console);
* MAVSDK-Python's ``examples/ftp_list_dir.py``, unchanged (from a checkout: ``third_party.script``).
"""
from __future__ import annotations

import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import third_party
from gcs_view import GcsView
from qgc import QgcFtp
from MAVProxy.modules.lib.param_ftp import ftp_param_decode

from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

pytestmark = pytest.mark.sitl(speedup=1)
RUN = Path(__file__).resolve().parents[1] / "third_party" / "run.py"   # (--mavsdk-grpc: import mavsdk = mavsdk_grpc)


@pytest.fixture
def vehicle(sitl):
    """The vehicle (`slung-sitl run` at real time, the test kit's ``sitl``)."""
    return sitl


def test_a_qgc_style_ftp_parameter_download_takes_well_under_2s(vehicle):
    with GcsView(vehicle.port) as view:
        view.wait_vehicle()
        t0 = time.monotonic()
        data = QgcFtp(view).download(b"@PARAM/param.pck?withdefaults=1")
        took = time.monotonic() - t0
    magic, num, total = struct.unpack("<HHH", data[:6])
    pdata = ftp_param_decode(data)
    assert magic == 0x671C and num == total and pdata is not None and len(pdata.params) == total
    assert {n.decode() for n, _, _ in pdata.params} >= {"SYSID_THISMAV", "RTL_ALT", "FS_GCS_ENABLE"}
    assert took < 2.0, took
    print(f"QGC-style FTP download of {total} parameters ({len(data)} bytes) in {took:.3f} s")


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy is not installed beside this interpreter")
def test_mavproxy_ftp_list(vehicle, tmp_path):
    with MavproxyConsole(vehicle.url, tmp_path) as mp:
        mp.expect("Received", 60)                         # its parameters (over FTP): connected
        mp.send("ftp list /")
        mp.expect(" D @PARAM", 20)
        mp.send("ftp list @PARAM")
        line = mp.expect("param.pck", 20)
        assert int(line.split()[-1]) > 1000, line
        mp.send("ftp crc @PARAM/param.pck")
        mp.expect("crc: @PARAM/param.pck 0x", 20)


def test_mavsdk_pythons_ftp_list_dir_example_runs_unchanged(vehicle, tmp_path):
    pytest.importorskip("mavsdk_grpc")
    example = third_party.script("mavsdk", "ftp_list_dir.py")
    import mavsdk_grpc
    server = Path(mavsdk_grpc.__file__).parent / "bin" / "mavsdk_server"
    with socket.socket() as s:             # the example talks to a mavsdk_server on localhost:50051
        if s.connect_ex(("127.0.0.1", 50051)) == 0:
            pytest.skip("port 50051 (the example's mavsdk_server) is in use")
    log = open(tmp_path / "mavsdk_server.log", "w")
    srv = subprocess.Popen([str(server), "-p", "50051", f"udpin://127.0.0.1:{vehicle.port}"], stdout=log,
                           stderr=subprocess.STDOUT)
    (tmp_path / "list_names.py").write_text(LIST_NAMES)
    try:
        r = subprocess.run([sys.executable, str(RUN), "--mavsdk-grpc", str(example)],
                           capture_output=True, text=True, timeout=120, cwd=tmp_path)
        # what the example printed as reprs, by name, through the same server
        names = subprocess.run([sys.executable, str(RUN), "--mavsdk-grpc", str(tmp_path / "list_names.py")],
                               capture_output=True, text=True, timeout=120, cwd=tmp_path)
    finally:
        srv.terminate()
        srv.wait(10)
        log.close()
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "-- Connected to drone!" in out, out[-3000:]
    assert out.count("directory list ListDirectoryData: [entries: [<mavsdk_grpc.ftp.FilesystemEntry") == 1, out
    assert names.stdout.split() == ["/", "@PARAM", "DIRECTORY", "APM", "DIRECTORY", "/@PARAM", "param.pck", "FILE",
                                    "/APM/LOGS", "LASTLOG.TXT", "FILE"] or \
        names.stdout.split() == ["/", "@PARAM", "DIRECTORY", "APM", "DIRECTORY", "/@PARAM", "param.pck", "FILE",
                                 "/APM/LOGS"], \
        names.stdout + names.stderr[-2000:]
    print(out.strip().splitlines()[-1])


LIST_NAMES = """
import asyncio
from mavsdk import System
async def run():
    drone = System(mavsdk_server_address="localhost", port=50051)
    await drone.connect()
    for d in ("/", "/@PARAM", "/APM/LOGS"):
        data = await drone.ftp.list_directory(d)
        print(d, *[f"{e.name} {e.entry_type.name}" for e in data.entries])
asyncio.run(run())
"""
