"""The TCP server (issue 30, part 8) against `slung-sitl run` in its own process.

Before: no cap on clients; at the descriptor limit the accept loop spun (8.4 s of CPU per 10 s with
259 held connections, nothing logged); ~10 % of back-to-back connects waited for a SYN retry (a listen
backlog of 8, one accept per wake)."""
from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
import time

import pytest

from slung_sitl.testing.vehicle import free_port


def _connect(port: int, timeout: float = 5.0) -> socket.socket:
    return socket.create_connection(("127.0.0.1", port), timeout=timeout)


def _served(sock: socket.socket, seconds: float) -> str:
    """"data" once a frame arrives, "closed" when the vehicle closes it, "silent" otherwise."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        r, _, _ = select.select([sock], [], [], 0.1)
        if r:
            try:
                return "data" if sock.recv(4096) else "closed"
            except ConnectionResetError:
                return "closed"
    return "silent"


@pytest.mark.sitl(speedup=1, tcp=True)
def test_clients_beyond_the_cap_are_closed_and_back_to_back_connects_wait_no_syn_retry(sitl):
    port = sitl.tcp_port
    held = [_connect(port) for _ in range(20)]
    try:
        states = [_served(s, 3.0) for s in held]
        assert states[:16] == ["data"] * 16 and states[16:] == ["closed"] * 4, states
    finally:
        for s in held:
            s.close()
    time.sleep(0.5)
    slowest = 0.0
    for _ in range(200):                   # a SYN retry is 1 s: a full backlog shows as one
        t0 = time.monotonic()
        s = _connect(port)
        slowest = max(slowest, time.monotonic() - t0)
        s.close()
    assert slowest < 0.9, slowest
    # and it still serves, once it has seen those 200 go (on a busy machine the last of them may still
    # count against the cap for a moment: a newcomer is then closed, as it should be)
    end = time.monotonic() + 20
    while True:
        s = _connect(port)
        state = _served(s, 3.0)
        s.close()
        if state == "data" or time.monotonic() > end:
            break
        time.sleep(0.5)
    assert state == "data"
    print(f"200 back-to-back connects: the slowest took {slowest * 1000:.1f} ms")


def _cpu_s(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_at_the_descriptor_limit_accept_backs_off_and_says_so_once(tmp_path):
    if not os.path.exists("/usr/bin/prlimit") or not os.path.exists("/proc/self/stat"):
        pytest.skip("needs prlimit and /proc (Linux)")
    port = free_port(socket.SOCK_STREAM)
    log = tmp_path / "vehicle.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(["/usr/bin/prlimit", "--nofile=32:32", sys.executable, "-m", "slung_sitl.cli", "run",
                                 "--tcp", str(port), "--tcp-clients", "500", "--out", "udp:127.0.0.1:9",
                                 "--state-dir", str(tmp_path / "state"), "--speedup", "1"],
                                stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    held = []
    try:
        end = time.monotonic() + 120
        while "sysid" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < end, log.read_text()[-2000:]
            time.sleep(0.2)
        for _ in range(60):                # more than the descriptors it has left: accept() fails
            held.append(_connect(port))
        time.sleep(2.0)
        cpu0, t0 = _cpu_s(proc.pid), time.monotonic()
        time.sleep(5.0)
        share = (_cpu_s(proc.pid) - cpu0) / (time.monotonic() - t0)
        assert proc.poll() is None
        text = log.read_text()
        assert share < 0.3, f"{share:.0%} of a core with connections waiting at the descriptor limit"
        assert text.count("TCP accept failed") == 1 and "Too many open files" in text, text[-2000:]
        for s in held:
            s.close()
        held = []
        time.sleep(2.5)                    # room again: it accepts again
        fresh = _connect(port)
        assert _served(fresh, 5.0) == "data"
        fresh.close()
    finally:
        for s in held:
            s.close()
        proc.terminate()
        proc.wait(20)
    print(f"descriptor limit: {share:.1%} of a core while 60 connections wait")
