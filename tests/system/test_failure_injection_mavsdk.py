"""MAVSDK-Python's ``failure_injection`` example, unchanged (PX4-flavoured: it sets PX4's SYS_FAILURE_EN,
arms, takes off, goes up 20 m, injects FailureUnit.SENSOR_GPS / FailureType.OFF, waits 20 s): the vehicle
answers MAV_CMD_INJECT_FAILURE as PX4 would where the semantics map (the GPS lost), and reacts as
ArduCopter does: GPS_RAW_INT without a fix, then "EKF variance" and the EKF failsafe's LAND. The script is
MAVSDK-Python's, not kept here (``third_party.script``: a checkout, or MAVSDK_EXAMPLES, or skipped); what
the vehicle did is read back from its .tlog."""
from __future__ import annotations

import socket
import sys
from pathlib import Path

import pytest
import third_party
from pymavlink import mavutil

from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from gcs_bridge.tlog import TlogWriter
from test_third_party_scripts import _run, _tlog

from slung_sitl.testing import free_port

RUN = Path(__file__).resolve().parents[1] / "third_party" / "run.py"


def test_mavsdk_failure_injection_example_runs_unchanged(tmp_path):
    pytest.importorskip("mavsdk_grpc")
    script = third_party.script("mavsdk", "failure_injection.py")
    v = build_vehicle(seed=0, state_dir=tmp_path / "state")
    tlog = TlogWriter(str(tmp_path / "flight.tlog"))
    port, grpc = free_port(), free_port(socket.SOCK_STREAM)    # (its fixed 14540 / 50051 moved by run.py)
    r = Runner(v, speedup=1.0, outs=[("127.0.0.1", port)], tlog=tlog)   # its waits: asyncio sleeps of real time
    r.start()
    try:
        code, lines = _run([sys.executable, str(RUN), "--mavsdk-grpc", "--mavsdk-ports", str(port), str(grpc), str(script)],
                           timeout=180)
    finally:
        r.close()
        assert r.error is None, r.error
    out = "\n".join(line for _, line in lines)
    assert code == 0 and "-- Injecting GPS failure" in out and "-- Disabling failure injection" in out, out[-3000:]
    log = _tlog(tmp_path / "flight.tlog")
    ours = [m for _, m in log if m.get_srcSystem() == 1 and m.get_srcComponent() == 1]
    acks = [m for m in ours if m.get_type() == "COMMAND_ACK" and m.command == mavutil.mavlink.MAV_CMD_INJECT_FAILURE]
    assert acks and acks[-1].result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert any(m.get_type() == "GPS_RAW_INT" and m.fix_type <= 1 for m in ours)
    texts = [m.text for m in ours if m.get_type() == "STATUSTEXT"]
    assert "EKF variance" in texts and "EKF Failsafe: changed to LAND Mode" in texts, texts[-15:]
    modes = [mavutil.mode_mapping_acm.get(m.custom_mode) for m in ours if m.get_type() == "HEARTBEAT"]
    assert "GUIDED" in modes and modes[-1] == "LAND"
    assert v.params["SYS_FAILURE_EN"] == 0                     # the script's last step
