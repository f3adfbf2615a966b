"""Not exposed by default (issue 10, hole 4), tested for real with two network namespaces made here:
the vehicle in one (198.18.0.1, RFC 2544's benchmarking range, on a veth made by the test), its GCS
(198.18.0.2) and a second host (198.18.0.3) in the other. On the old main the sockets bound 0.0.0.0
and the second host could arm the vehicle and set FS_GCS_ENABLE=0 (persisted) without signing.

Now: the output binds the interface that reaches its GCS, only that host is heard (``--allow`` adds
others), and the console warns loudly that the vehicle is reachable without signing. Needs root and
iproute2 (``.ci/run`` installs it); skipped with the reason when namespaces cannot be made."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

VEH, GCS, OTHER = "198.18.0.1", "198.18.0.2", "198.18.0.3"

PROBE = textwrap.dedent("""
    import json, socket, sys, time
    from pymavlink.dialects.v20 import ardupilotmega as mav
    gcs_ip, other_ip = sys.argv[1], sys.argv[2]
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); gcs.bind((gcs_ip, 14550)); gcs.settimeout(1.0)
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); other.bind((other_ip, 0)); other.settimeout(0.2)
    p = mav.MAVLink(None); p.robust_parsing = True
    g, o = mav.MAVLink(None, 255, 190), mav.MAVLink(None, 254, 190)
    out = {"vehicle": None, "other_answers": [], "gcs_value": None}
    t0 = time.monotonic()
    while out["vehicle"] is None and time.monotonic() - t0 < 30:
        try:
            data, addr = gcs.recvfrom(65535)
        except socket.timeout:
            continue
        if any(m.get_type() == "HEARTBEAT" for m in p.parse_buffer(data) or []):
            out["vehicle"] = addr
    v = tuple(out["vehicle"])
    # the second host: arm, FS_GCS_ENABLE=0, and a heartbeat as a GCS
    for _ in range(3):
        other.sendto(o.param_set_encode(1, 1, b"FS_GCS_ENABLE", 0, mav.MAV_PARAM_TYPE_INT32).pack(o), v)
        other.sendto(o.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0).pack(o), v)
        time.sleep(0.2)
    t1 = time.monotonic()
    while time.monotonic() - t1 < 2:
        try:
            data, _ = other.recvfrom(65535)
            out["other_answers"] += [m.get_type() for m in p.parse_buffer(data) or []]
        except socket.timeout:
            pass
    # the GCS reads FS_GCS_ENABLE: still 1
    gcs.sendto(g.param_request_read_encode(1, 1, b"FS_GCS_ENABLE", -1).pack(g), v)
    t2 = time.monotonic()
    while out["gcs_value"] is None and time.monotonic() - t2 < 5:
        try:
            data, _ = gcs.recvfrom(65535)
        except socket.timeout:
            continue
        for m in p.parse_buffer(data) or []:
            if m.get_type() == "PARAM_VALUE" and m.param_id == "FS_GCS_ENABLE":
                out["gcs_value"] = m.param_value
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                out["armed"] = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    print(json.dumps(out), flush=True)
""")


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=20)


@pytest.fixture
def namespaces():
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    if shutil.which("ip") is None:
        pytest.skip("iproute2 ('ip') is not installed (.ci/run installs it)")
    tag = str(os.getpid() % 100000)
    nv, ng = f"slv{tag}", f"slg{tag}"
    try:
        _ip("netns", "add", nv)
        _ip("netns", "add", ng)
        _ip("link", "add", f"vv{tag}", "type", "veth", "peer", "name", f"vg{tag}")
        _ip("link", "set", f"vv{tag}", "netns", nv)
        _ip("link", "set", f"vg{tag}", "netns", ng)
        for ns, dev, addrs in ((nv, f"vv{tag}", [VEH]), (ng, f"vg{tag}", [GCS, OTHER])):
            for a in addrs:
                _ip("-n", ns, "addr", "add", f"{a}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
    except subprocess.CalledProcessError as e:
        for ns in (nv, ng):
            _ip("netns", "del", ns, check=False)
        pytest.skip(f"cannot make network namespaces here: {e.stderr.strip()}")
    yield nv, ng
    for ns in (nv, ng):
        _ip("netns", "del", ns, check=False)


def test_only_the_gcs_host_is_heard_the_output_binds_its_interface_and_the_console_warns(namespaces, tmp_path):
    nv, ng = namespaces
    state = tmp_path / "state"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    veh = subprocess.Popen(["ip", "netns", "exec", nv, sys.executable, "-m", "slung_sitl.cli", "run",
                            "--out", f"udp:{GCS}:14550", "--duration", "25", "--state-dir", str(state)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        probe = subprocess.run(["ip", "netns", "exec", ng, sys.executable, "-c", PROBE, GCS, OTHER],
                               capture_output=True, text=True, timeout=60, env=env)
        assert probe.returncode == 0, probe.stderr
        got = json.loads(probe.stdout.strip().splitlines()[-1])
        sockets = _ip("netns", "exec", nv, "ss", "-uanH", check=False).stdout if shutil.which("ss") else ""
    finally:
        veh.terminate()
        console = veh.communicate(timeout=20)[0]
    assert got["vehicle"][0] == VEH
    assert got["other_answers"] == [], got                 # the second host is not even answered
    assert got["gcs_value"] == 1 and got.get("armed") is False
    saved = state / "params.json"                            # nothing was set, so nothing saved
    assert not saved.exists() or json.loads(saved.read_text())["FS_GCS_ENABLE"] == 1
    assert "WARNING: reachable from other hosts (198.18.0.2) WITHOUT SIGNING" in console
    if sockets:   # the local address column: bound to the veth's address, not the wildcard
        local = [line.split()[3] for line in sockets.splitlines() if line.strip()]
        assert local and all(a.startswith(f"{VEH}:") for a in local), sockets
