"""``slung-sitl fleet``: several vehicles in one loop, ArduPilot's instance convention, one shared port,
and (slow) ten vehicles holding real time while a pymavlink GCS flies each a short mission."""
from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from slung_sitl.bench.realtime import GcsProcess
from slung_sitl.fleet import Fleet
from slung_sitl.cli import main as cli_main


def _free_port_block(n: int, step: int = 10) -> int:
    """A UDP port p with p, p + step, ... p + (n - 1) step free on the loopback (now)."""
    for _ in range(50):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        base = s.getsockname()[1]
        s.close()
        if base + step * n >= 65535:
            continue
        socks = []
        try:
            for k in range(n):
                t = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(t)
                t.bind(("127.0.0.1", base + step * k))
            return base
        except OSError:
            continue
        finally:
            for t in socks:
                t.close()
    raise RuntimeError("no free block of UDP ports")


def _conn(port):
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                      dialect="ardupilotmega")


def _heartbeats(m, seconds: float, start_timeout: float = 0.0) -> set[int]:
    """The sysids of the vehicles (compid 1, an autopilot) heard on ``m`` within ``seconds`` from the
    first one heard, which is waited for up to ``start_timeout`` more (a process starting on a busy machine)."""
    seen, end = set(), time.monotonic() + seconds + start_timeout
    started = start_timeout <= 0
    while time.monotonic() < end:
        if not started and seen:
            started, end = True, time.monotonic() + seconds
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if hb is not None and hb.get_srcComponent() == 1 and hb.autopilot != mavutil.mavlink.MAV_AUTOPILOT_INVALID:
            seen.add(hb.get_srcSystem())
    return seen


def test_instances_have_their_own_sysid_ports_seed_and_state(tmp_path):
    base = _free_port_block(3)
    conns = [_conn(base + 10 * k) for k in range(3)]
    fleet = Fleet(3, outs=[("127.0.0.1", base)], state_dir=tmp_path, seed=7, reports=False).start()
    try:
        for k, m in enumerate(conns):
            assert _heartbeats(m, 3.0) == {k + 1}            # instance k: sysid k + 1 on port + 10 k only
        assert [v.seed for v in fleet.vehicles] == [7, 8, 9]
        assert [int(v.params["SYSID_THISMAV"]) for v in fleet.vehicles] == [1, 2, 3]
        # each has its own state: a parameter set on instance 1 persists in its dir only
        fleet.vehicles[1].params.set("WPNAV_SPEED", 345.0)
        assert (tmp_path / "instance-1" / "params.json").exists()
        assert not (tmp_path / "instance-0" / "params.json").exists()
        assert fleet.loop.error is None
    finally:
        fleet.close()
        for m in conns:
            m.close()


def test_shared_port_shows_every_vehicle_as_its_own_system(tmp_path):
    port = _free_port_block(1)
    m = _conn(port)
    fleet = Fleet(3, outs=[("127.0.0.1", port)], shared_port=True, state_dir=tmp_path, reports=False).start()
    try:
        assert _heartbeats(m, 3.0) == {1, 2, 3}
        m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        # a command to system 2 is answered by system 2 alone and changes its mode only
        m.mav.command_long_send(2, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
        acks, end = [], time.monotonic() + 5.0
        while time.monotonic() < end and not acks:
            a = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
            if a is not None and a.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE:
                acks.append(a.get_srcSystem())
        time.sleep(0.5)
        while (a := m.recv_match(type="COMMAND_ACK", blocking=False)) is not None:
            acks.append(a.get_srcSystem())
        assert acks == [2]
        assert [v.mode.value for v in fleet.vehicles] == ["LOITER", "GUIDED", "LOITER"]
    finally:
        fleet.close()
        m.close()


def test_fleet_command_refuses_bad_counts(capsys):
    assert cli_main(["fleet", "--count", "0"]) == 2
    assert "--count 0" in capsys.readouterr().out
    assert cli_main(["fleet", "--count", "3", "--shared-port", "--processes", "2"]) == 2
    assert "--processes 1" in capsys.readouterr().out


@pytest.mark.slow
def test_ten_vehicles_hold_real_time_while_a_gcs_flies_each_a_mission(tmp_path):
    """10 vehicles at speed-up 1 in one process; one pymavlink GCS process per vehicle uploads a short
    mission (take off 5 m, 10 m east, land) and flies it. Every vehicle keeps sim/wall >= 0.98 from
    the first upload to the last landing, and writes its flight report. Only meaningful on a machine
    that is not busy with other work (2 cores: 10 GCS processes parse all the telemetry too)."""
    n = 10
    base = _free_port_block(n)
    fleet = Fleet(n, outs=[("127.0.0.1", base)], state_dir=tmp_path)
    gcss = [GcsProcess(base + 10 * k) for k in range(n)]
    fleet.start()
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end and not all(g.saw("ready") for g in gcss):
            time.sleep(0.2)
        assert all(g.saw("ready") for g in gcss), [g.seen for g in gcss]
        s0, w0 = [v.time_s for v in fleet.vehicles], time.monotonic()
        for g in gcss:
            g.send("mission")
        end = time.monotonic() + 240
        while time.monotonic() < end and not all(g.saw("done") for g in gcss):
            time.sleep(0.2)
        wall = time.monotonic() - w0
        ratios = [(v.time_s - s) / wall for v, s in zip(fleet.vehicles, s0)]
        print(f"fleet of {n}: {wall:.1f} s wall, sim/wall min {min(ratios):.4f} max {max(ratios):.4f}")
        assert all(g.saw("done") and not g.saw("error") for g in gcss), [g.seen for g in gcss]
        assert min(ratios) >= 0.98, ratios
        assert fleet.loop.error is None
    finally:
        for g in gcss:
            g.close()
        fleet.close()
    for k in range(n):
        assert list((tmp_path / f"instance-{k}" / "reports").glob("flight-1.json")), k


def test_processes_split_the_instances(tmp_path):
    """--processes 2: two child processes, each its share of the instances, ports and state dirs as
    in one process."""
    base = _free_port_block(3)
    conns = [_conn(base + 10 * k) for k in range(3)]
    proc = subprocess.Popen([sys.executable, "-m", "slung_sitl.cli", "fleet", "--count", "3", "--processes", "2",
                             "--out", f"udp:127.0.0.1:{base}", "--state-dir", str(tmp_path), "--duration", "180"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # each child loads the kernels first (2 s idle, far longer on a busy machine, a minute on a cold
        # cache): wait for each vehicle's first heartbeat, then 3 s in which only its own may be heard
        for k, m in enumerate(conns):
            assert _heartbeats(m, 3.0, start_timeout=120.0) == {k + 1}
    finally:
        proc.terminate()
        out = proc.communicate(timeout=30)[0]
        for m in conns:
            m.close()
    assert "slung-sitl fleet: 2 vehicles" in out and "slung-sitl fleet: 1 vehicle," in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["instance-0", "instance-1", "instance-2"]
