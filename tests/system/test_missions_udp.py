"""Sampling missions end to end over real UDP: the vehicle runs as `slung-sitl run` in its own
process at --speedup max, and a ground client (pymavlink, or real MAVProxy) uploads and flies the
mission. Each flight ends with the vehicle's own report (JSON), which the assertions read."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from mission.builtin import builtin_mission_items, builtin_mission_yaml
from mission.items import Cmd, MissionItem
from slung_sitl.demo import fly_mission
from slung_sitl.testing import mavlink
from slung_sitl.testing.mavproxy import MavproxyConsole, mavproxy_available

SLUNG = [sys.executable, "-m", "slung_sitl.cli"]


def assert_sampled_and_home(res, min_ml=245.0):
    s = res["summary"]
    assert s, f"no flight report; texts: {res['texts'][-10:]}"
    assert s["landed"] and s["disarmed"], s
    assert s["final_distance_from_home_m"] < 1.0
    assert s["canister_on_ground"]
    assert s["samples"] and all(x["volume_ml"] >= min_ml for x in s["samples"]), s["samples"]


@pytest.mark.parametrize("controller", ["adrc", "pid", "lqr"])
def test_builtin_mission_over_udp(controller, tmp_path):
    res = fly_mission(controller=controller, out_dir=tmp_path, quiet=True, timeout=240)
    assert res["ok"], res["texts"][-10:]
    assert res["phases"][:5] == ["approach", "settle", "dip", "fill", "ascend"]
    assert_sampled_and_home(res)
    assert res["summary"]["samples"][0]["outcome"] == "filled"
    assert res["summary"]["controller"] == controller.upper()
    for ext in ("json", "md", "png"):
        assert Path(res["report"][ext]).stat().st_size > 200


def test_two_sample_points(tmp_path):
    doc = yaml.safe_load(builtin_mission_yaml())
    first = doc["samples"][0]
    second = dict(first, name="further out", east_m=first["east_m"] - 20.0, north_m=10.0, volume_ml=150)
    doc["samples"].append(second)
    src = tmp_path / "two.yaml"
    src.write_text(yaml.safe_dump(doc))
    wpl = tmp_path / "two.waypoints"
    r = subprocess.run(SLUNG + ["plan", str(src), "-o", str(wpl)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    from mission.formats import read_wpl

    items = read_wpl(wpl.read_text())
    assert [i.command for i in items].count(Cmd.SAMPLE) == 2
    res = fly_mission(items, out_dir=tmp_path / "out", quiet=True, timeout=300)
    assert res["ok"], res["texts"][-10:]
    s = res["summary"]
    assert [x["outcome"] for x in s["samples"]] == ["filled", "filled"]
    assert s["samples"][0]["volume_ml"] >= 245 and s["samples"][1]["volume_ml"] >= 145
    assert_sampled_and_home(res, min_ml=145)


def test_fill_the_vehicle_cannot_lift_is_cut_short_in_flight(tmp_path):
    """At 50 % charge the battery's rest voltage (11.5 V) lets the upload through (the vehicle could
    lift 261 mL), but under load in flight it sags: at the sample the executor reduces the target to
    what it can lift, and stops the fill there if the voltage sags further while it fills. (Which of the
    two ends the fill depends on the voltage at the sample, so on when MISSION_START reached the
    vehicle in sim time: flat out, wall-clock timing.)"""
    cfg = tmp_path / "half.yaml"
    cfg.write_text("plant:\n  battery:\n    initial_soc: 0.5\n")
    res = fly_mission(config=cfg, out_dir=tmp_path / "out", quiet=True, timeout=240)
    s = res["summary"]
    assert s and s["landed"] and s["disarmed"] and s["final_distance_from_home_m"] < 1.0
    smp = s["samples"][0]
    assert smp["outcome"] in ("lift_limit", "filled"), smp
    assert 100 < smp["volume_ml"] < 245 and smp["target_ml"] < 245, smp
    assert any("reduced to" in t and "the vehicle can lift" in t for t in res["texts"]), res["texts"]
    if smp["outcome"] == "lift_limit":
        assert any("fill stopped at" in t for t in res["texts"]), res["texts"]


def test_plan_refuses_a_volume_it_cannot_lift(tmp_path):
    doc = yaml.safe_load(builtin_mission_yaml())
    doc["samples"][0]["volume_ml"] = 520
    src = tmp_path / "heavy.yaml"
    src.write_text(yaml.safe_dump(doc))
    r = subprocess.run(SLUNG + ["plan", str(src), "-o", str(tmp_path / "x.waypoints")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert "samples[0].volume_ml" in r.stdout + r.stderr and "lift" in r.stdout + r.stderr
    assert not (tmp_path / "x.waypoints").exists()


def test_gcs_loss_during_fill_rtl_and_safe_landing(tmp_path):
    lost = {}

    def on_text(client, text):
        if "fill:" in text and not lost:
            lost["at"] = time.monotonic()
            client.pause_heartbeat(True)  # the GCS goes silent while the canister fills

    res = fly_mission(speedup=6, out_dir=tmp_path, quiet=True, timeout=240,
                      params={"SAMPLE_FS_GCS": 1, "FS_GCS_TIMEOUT": 2, "SAMPLE_VOLUME": 400}, on_text=on_text,
                      items=[i if i.command != Cmd.SAMPLE else MissionItem(**{**i.__dict__, "param1": 0.0})
                             for i in builtin_mission_items()])
    s = res["summary"]
    assert lost, "never reached the fill phase"
    assert any("GCS" in t for t in res["texts"]), res["texts"][-15:]
    assert any(f["name"] == "gcs" for f in s["failsafes"])
    assert [p["phase"] for p in s["phases"]].count("RTL:fly") + sum(p["phase"].startswith("RTL") for p in s["phases"]) > 0
    assert s["landed"] and s["disarmed"] and s["final_distance_from_home_m"] < 1.0
    assert s["canister_on_ground"]
    assert 0 < s["samples"][0]["volume_ml"] < 400 if s["samples"] else True


def test_sample_over_dry_land_refused_at_upload(sitl):
    c = sitl.mavlink()
    items = builtin_mission_items()
    home = items[0]
    dry = [MissionItem(**{**i.__dict__, "x": home.x, "y": home.y + 0.0003}) if i.seq == 3 else i
           for i in items]                               # the SAMPLE's waypoint over dry land
    ack = c.upload_mission(dry, check=False)
    assert ack != mavlink.MAV_MISSION_ACCEPTED
    assert any("not over water" in t for _, _, t in c.texts)
    # the stored mission is unchanged (empty): download it
    c.send("mission_request_list_send", c.target_system, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    cnt = c.recv({"MISSION_COUNT"}, 5)
    assert cnt is not None and cnt.count <= 1
    assert c.upload_mission(items) == mavlink.MAV_MISSION_ACCEPTED


@pytest.mark.skipif(not mavproxy_available(), reason="MAVProxy not installed")
# a person typing into MAVProxy works in wall time: at --speedup max the vehicle's 10 s auto-disarm
# (sim time) would pass between `arm throttle` and `mode auto`, so this runs at 5x
@pytest.mark.sitl(speedup=5)
def test_mavproxy_wp_load_of_planned_mission_flies_to_completion(sitl, tmp_path):
    """`slung-sitl plan` writes the built-in mission as QGC WPL 110; MAVProxy (default modules)
    loads it with `wp load`, then `mode guided`, `arm throttle`, `mode auto`."""
    src = tmp_path / "m.yaml"
    r = subprocess.run(SLUNG + ["plan", "--example"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    src.write_text(r.stdout)
    wpl = tmp_path / "m.waypoints"
    r = subprocess.run(SLUNG + ["plan", str(src), "-o", str(wpl)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert wpl.read_text().startswith("QGC WPL 110")
    mp = MavproxyConsole(sitl.url, tmp_path)
    send, expect = mp.send, mp.expect
    try:
        expect("Received", timeout=60)        # its parameter download finished
        send(f"wp load {wpl}")
        expect("Sent all", timeout=30)
        send("wp list")
        expect("Requesting", timeout=30)
        send("mode guided")
        expect("GUIDED", timeout=20)
        time.sleep(1.0)
        send("arm throttle")
        expect("ARMED", timeout=20)
        send("mode auto")
        expect("AUTO", timeout=20)
        deadline = time.monotonic() + 120
        report = None
        while time.monotonic() < deadline:
            if sitl.report_paths():
                report = sitl.report()
                break
            mp.next_line(0.5)
        assert report is not None, "no flight report; MAVProxy said:\n" + "\n".join(mp.log[-40:])
        assert report.get("samples") and report["samples"][0]["outcome"] == "filled", (report, mp.log[-40:])
        assert report["samples"][0]["volume_ml"] >= 245
        assert report["landed"] and report["disarmed"] and report["final_distance_from_home_m"] < 1.0
        assert any("SAMPLE 4: fill" in x for x in mp.log), "MAVProxy did not show the phase messages"
    finally:
        mp.close()


def _entries(server) -> int:
    """How many things the mission server holds in its own tables (not its collaborators)."""
    n = 0
    for name, value in vars(server).items():
        if name in ("out", "stores"):
            continue
        if isinstance(value, (set, dict, list, tuple)):
            n += len(value)
    return n


def test_per_peer_state_of_the_mission_server_stays_bounded_over_real_sockets():
    """Issue 30, hole 5: one legacy MISSION_REQUEST from each new (address, port) grew a table of the
    mission server forever (~260 B per pair: 197 -> 244 MB over 180k pairs). 3,000 source ports, one
    request each, over real UDP: the server's own tables hold at most the one upload per mission type
    and the one just finished, and every request is answered (item 0: home)."""
    import socket

    from autopilot.sitl import build_vehicle
    from gcs_bridge.runner import Runner
    from pymavlink.dialects.v20 import ardupilotmega as mav
    from slung_sitl.testing import free_port

    v = build_vehicle(seed=0)
    port = free_port()
    r = Runner(v, speedup=1.0, outs=[("127.0.0.1", port)])
    r.start()
    try:
        vehicle = ("127.0.0.1", r.adapter.local_ports[0])
        enc = mav.MAVLink(None, 255, 190)
        frame = enc.mission_request_encode(1, 1, 0, 0).pack(enc)
        parser = mav.MAVLink(None)
        answered = 0
        for k in range(3000):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.settimeout(5.0)
            s.sendto(frame, vehicle)
            if k % 100 == 0:      # one in a hundred waits for its answer (the rest are answered unread)
                t0 = time.monotonic()
                while time.monotonic() - t0 < 5.0:
                    try:
                        msgs = parser.parse_buffer(s.recv(65536)) or []
                    except OSError:
                        break
                    if any(m.get_type() in ("MISSION_ITEM", "MISSION_ACK") for m in msgs):
                        answered += 1
                        break
            s.close()
        time.sleep(0.5)
        assert _entries(r.core.missions) <= 4, {k: len(v) for k, v in vars(r.core.missions).items()
                                                if isinstance(v, (set, dict, list))}
        assert answered == 30
    finally:
        r.close()
        assert r.error is None, r.error
