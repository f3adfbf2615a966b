"""One peer never hurts another (issue 30, parts 1-4 and 6), over real UDP against `slung-sitl run` in
its own process, each attack from a process of its own. The measure is the real GCS's view
(:class:`gcs_view.GcsView`): heartbeat gaps <= 1.5 s and GLOBAL_POSITION_INT within 10 % of its
rate during and after the attack, its parameter list complete within 5 s, no failsafe while it beats.
The figures these tests print are the ones in docs/mavlink.md, "Security"."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from gcs_view import ATTACKER_PRELUDE, GcsView, rss_mb
from pymavlink.dialects.v20 import ardupilotmega as mav


pytestmark = pytest.mark.sitl(speedup=1)
GUIDED = 4


def _attacker(script: str, *args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", ATTACKER_PRELUDE + textwrap.dedent(script), *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen, timeout: float = 30.0) -> str:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err[-2000:]
    return out


@pytest.fixture
def vehicle(sitl):
    """The vehicle (`slung-sitl run` at real time, the test kit's ``sitl``)."""
    return sitl


@pytest.fixture
def view(vehicle):
    g = GcsView(vehicle.port)
    g.start()
    g.wait_vehicle()
    yield g
    g.close()


def _hover(vehicle, alt=5.0):
    c = vehicle.mavlink()
    c.set_mode("GUIDED")
    c.arm()
    c.takeoff(alt, tolerance_m=0.6)
    return c


FTP_BURSTS = """
    # open @PARAM/param.pck as an FTP session of our own, then BurstReadFile with 1-byte reads
    # (one frame per byte of the file) RATE times a wall second for SECONDS
    rate, seconds = float(sys.argv[3]), float(sys.argv[4])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); s.setblocking(False)
    enc = mav.MAVLink(None, 200, 190); parser = mav.MAVLink(None)
    def ftp(seq, op, size=0, offset=0, data=b""):
        hdr = struct.pack("<HBBBBBBI", seq, 0, op, size, 0, 0, 0, offset)
        s.sendto(enc.file_transfer_protocol_encode(0, 1, 1, list((hdr + data).ljust(251, b"\\0"))).pack(enc), (host, port))
    def drain():
        n = 0
        while True:
            try:
                d = s.recv(65535)
            except BlockingIOError:
                return n
            n += sum(1 for m in parser.parse_buffer(d) or [] if m.get_type() == "FILE_TRANSFER_PROTOCOL")
    path = b"@PARAM/param.pck"
    ftp(1, 4, len(path), 0, path)
    time.sleep(0.3)
    frames = drain()
    t0 = time.monotonic(); sent = 0
    while time.monotonic() - t0 < seconds:
        if sent < (time.monotonic() - t0) * rate:
            ftp(3 + 2 * sent, 15, 1, 0); sent += 1
        frames += drain()
        time.sleep(0.002)
    time.sleep(0.5)
    print(sent, frames + drain())
"""


def test_ftp_burst_reads_cannot_black_out_telemetry(vehicle, view):
    """Part 1: 20 BurstReadFile requests a wall second, 1-byte reads (every byte of the parameter file
    a frame of its own), for 10 s from a second local peer. Before: the GCS had no heartbeat for
    10.3 s, the vehicle at 100 % of a core, a LAND right after unanswered."""
    attack = _attacker(FTP_BURSTS, *view.vehicle, 20, 10)
    t0 = time.monotonic()
    time.sleep(10.5)
    during = view.link_ok(t0 + 0.5, time.monotonic(), "during 20 FTP bursts/s")
    asked = time.monotonic()        # (before the send: the view's thread may record the ACK first)
    view.send(view.mav.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 9, 0, 0, 0, 0, 0))
    sent, frames = map(int, _finish(attack).split())
    ack = view.wait(lambda: [a for t, a in view.acks if t >= asked and a.command == mav.MAV_CMD_DO_SET_MODE],
                    3.0, "the LAND's COMMAND_ACK")
    assert ack
    t1 = time.monotonic()
    time.sleep(5.0)
    after = view.link_ok(t1, time.monotonic(), "after the FTP bursts")
    assert sent >= 150 and frames > 0, (sent, frames)          # the attack ran, and FTP still answers
    print("FTP bursts", sent, "requests,", frames, "FTP frames back;", during, after)


ROUTER = """
    # a router in front of a GCS (system 255, its 1 Hz heartbeat) and a companion computer (system
    # 2) streaming RATE frames a wall second from ONE source port, for SECONDS
    rate, seconds = float(sys.argv[3]), float(sys.argv[4])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
    gcs, cc = mav.MAVLink(None, 255, 190), mav.MAVLink(None, 2, 191)
    beat = gcs.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    cc_beat = cc.heartbeat_encode(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    t0 = time.monotonic(); n = beats = 0; next_beat = t0
    while time.monotonic() - t0 < seconds:
        now = time.monotonic()
        if now >= next_beat:
            next_beat += 1.0
            s.sendto(beat.pack(gcs), (host, port)); s.sendto(cc_beat.pack(cc), (host, port)); beats += 1
        while n < (now - t0) * rate:
            i = n % 50
            if i == 0:
                m = gcs.param_request_read_encode(1, 1, b"RTL_ALT", -1); f = m.pack(gcs)
            else:
                m = cc.vision_position_estimate_encode(int(now * 1e6), 0.1 * i, 0, -5, 0, 0, 0); f = m.pack(cc)
            s.sendto(f, (host, port)); n += 1
        time.sleep(0.001)
    print(n, beats)
"""


def test_a_gcs_that_sends_1000_frames_a_second_keeps_its_link(vehicle, view):
    """Part 2: the GCS's own heartbeats come through a router that also carries a companion
    computer's 1,000 frames a wall second, all from one source port, while the vehicle hovers with
    FS_GCS_TIMEOUT 2 s. Before: 60 % of that port's datagrams were dropped unparsed, heartbeats
    included, and the GCS failsafe landed a vehicle whose GCS was beating."""
    c = _hover(vehicle)
    c.set_param("FS_GCS_TIMEOUT", 2)
    view.beat = False                                # the router's heartbeats are the GCS's link now
    router = _attacker(ROUTER, *view.vehicle, 1000, 15)
    time.sleep(1.0)
    c.pause_heartbeat(True)
    t0 = time.monotonic()
    sent, beats = map(int, _finish(router, 40).split())
    t1 = time.monotonic()
    c.pause_heartbeat(False)
    assert sent >= 13000, sent
    during = view.link_ok(t0, t1, "during a 1000 frames/s GCS router")
    assert not view.failsafe_texts(t0), view.failsafe_texts(t0)
    assert {m for t, m, _ in view.modes if t >= t0} == {GUIDED}
    time.sleep(3.0)
    print("router", sent, "frames,", beats, "GCS heartbeats;", during)


MANY_PORTS_LIST = """
    # PORTS source ports, each sending one PARAM_REQUEST_LIST (as fast as they can be opened)
    ports = int(sys.argv[3])
    enc = mav.MAVLink(None, 240, 190)
    req = enc.param_request_list_encode(1, 1).pack(enc)
    for i in range(ports):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
        s.sendto(req, (host, port)); s.close()
    print(ports)
"""


def test_a_thousand_ports_asking_for_parameters_leave_the_gcs_list_complete_in_5s(vehicle, view):
    """Part 3: 1,000 source ports each send one PARAM_REQUEST_LIST, then the real GCS asks for its own
    list. Before: one queue for every peer, the GCS's list waited behind ~142k values (> 60 s)."""
    rss0 = rss_mb(vehicle.proc.pid)
    t0 = time.monotonic()
    _finish(_attacker(MANY_PORTS_LIST, *view.vehicle, 1000))
    view.params.clear()
    asked = time.monotonic()
    view.send(view.mav.param_request_list_encode(1, 1))
    done = view.wait(lambda: view.param_count and len([i for i, t in view.params.items() if t >= asked])
                     >= view.param_count and time.monotonic(), 10.0, "the GCS's whole parameter list")
    took = done - asked
    assert took < 5.0, took
    time.sleep(3.0)
    figures = view.link_ok(t0, time.monotonic(), "while 1000 ports ask for the parameter list")
    figures["rss_growth_mb"] = round(rss_mb(vehicle.proc.pid) - rss0, 1)
    assert figures["rss_growth_mb"] < 20, figures       # per-peer state is bounded
    print(f"1000 ports x PARAM_REQUEST_LIST: the GCS's {view.param_count} parameters in {took:.2f} s;", figures)


CHURN = """
    # NEW fresh source ports every 0.5 s, each sending one GCS heartbeat, for SECONDS
    new, seconds = int(sys.argv[3]), float(sys.argv[4])
    enc = mav.MAVLink(None, 250, 190)
    beat = enc.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(enc)
    t0 = time.monotonic(); n = 0; held = []
    while time.monotonic() - t0 < seconds:
        for _ in range(new):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
            s.sendto(beat, (host, port)); held.append(s); n += 1
        held, old = held[-200:], held[:-200]
        for s in old:
            s.close()
        time.sleep(0.5)
    print(n)
"""


def test_a_second_gcs_is_not_evicted_by_newcomers(vehicle, view):
    """Part 4: a second GCS that connected by sending to the vehicle's port (a learned peer, not an
    --out) keeps its telemetry while another process sends heartbeats from 10 new ports every 0.5 s.
    Before: the vehicle kept the last 8 learned peers and the second GCS lost its telemetry."""
    with GcsView(vehicle=view.vehicle, sysid=254) as second:
        second.wait_vehicle(10.0)
        time.sleep(1.0)
        rss0 = rss_mb(vehicle.proc.pid)
        churn = _attacker(CHURN, *view.vehicle, 10, 12)
        t0 = time.monotonic()
        n = int(_finish(churn, 40))
        t1 = time.monotonic()
        figures = second.link_ok(t0 + 0.5, t1, "the second GCS while 20 new ports/s beat")
        time.sleep(3.0)
        after = second.link_ok(t1, time.monotonic(), "the second GCS after the churn")
        after["rss_growth_mb"] = round(rss_mb(vehicle.proc.pid) - rss0, 1)
        assert after["rss_growth_mb"] < 20, after
    print("churn", n, "ports;", figures, after)


def test_a_paused_process_reads_the_gcs_heartbeats_before_it_judges_the_link(vehicle, view):
    """Part 6: SIGSTOP for 10 s, SIGCONT, the GCS beating all along (its heartbeats wait in the socket).
    Before: within 0.2 s "Failsafe: GCS link lost: RTL". Now the stall is reported as a stall
    (the runner's "cannot keep pace") and the flight goes on."""
    _hover(vehicle)
    view.beat = True
    time.sleep(1.0)
    os.kill(vehicle.proc.pid, signal.SIGSTOP)
    try:
        time.sleep(10.0)
    finally:
        os.kill(vehicle.proc.pid, signal.SIGCONT)
    resumed = time.monotonic()
    view.wait(lambda: [t for t in view.heartbeats if t > resumed], 5.0, "a heartbeat after SIGCONT")
    time.sleep(3.0)
    texts = [txt for t, _, txt in view.texts if t >= resumed]
    assert not view.failsafe_texts(resumed), texts
    assert {m for t, m, _ in view.modes if t >= resumed} == {GUIDED}, texts
    assert any("cannot keep pace" in t for t in texts), texts
    print("after SIGSTOP 10 s:", texts)
