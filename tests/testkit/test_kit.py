"""The kit's vehicle and client against real vehicles (`slung-sitl run` child processes)."""
from __future__ import annotations

import socket
import time

import pytest
from pymavlink import mavutil

from gcs_bridge.runner import LAG_WARN_S
from mission.builtin import builtin_mission_items
from mission.items import Cmd, MissionItem
from slung_sitl.testing import SitlError, SitlVehicle
from slung_sitl.testing import vehicle as kit_vehicle


@pytest.mark.parametrize("speedup", [5, "max"])
def test_a_wait_counts_simulated_seconds_whatever_the_speedup(speedup, sitl_factory):
    v = sitl_factory(speedup=speedup)
    c = v.client()
    t0, w0 = c.sim_time, time.monotonic()
    v.sleep(3.0)
    waited_sim, waited_wall = c.sim_time - t0, time.monotonic() - w0
    assert waited_sim >= 3.0
    # at max speed-up a wall millisecond is ~0.1 simulated s: the wait ends at the first message past
    # 3 s, a little later on a loaded machine, never the 3 wall seconds (~300 simulated s) a wall wait takes
    assert waited_sim < (4.5 if speedup == 5 else 15.0)
    if speedup == 5:
        # paced: 3 simulated s cannot pass much sooner than 0.6 wall s at 5x (flat out they take ~0.01 s).
        # "Much": when the wait starts the vehicle may trail its schedule by up to the runner's
        # LAG_WARN_S (a loaded machine descheduled it) and catch up at once, and the last message the
        # client has is up to a stream interval older than the vehicle's clock
        assert waited_wall >= (3.0 - LAG_WARN_S - 0.2) / 5
        assert c.get_param("SIM_SPEEDUP") == 5   # booted fast, then set to the pace asked for


def test_the_users_url_and_the_kits_client_see_the_same_vehicle(sitl):
    own = mavutil.mavlink_connection(sitl.url, source_system=254)
    try:
        hb = own.wait_heartbeat(timeout=10)
        assert hb.get_srcSystem() == sitl.client().target_system == 1
    finally:
        own.close()
    assert sitl.url == sitl.url            # reading it again gives the same port


def test_a_refused_upload_raises_with_the_vehicles_reason(sitl):
    c = sitl.mavlink()
    items = builtin_mission_items()
    anchor = next(i.seq - 1 for i in items if i.command == Cmd.SAMPLE)      # the SAMPLE's waypoint
    dry = [MissionItem(**{**i.__dict__, "x": items[0].x, "y": items[0].y + 0.0003}) if i.seq == anchor else i
           for i in items]
    with pytest.raises(SitlError, match="refused.*not over water"):
        c.upload_mission(dry)


@pytest.mark.sitl(params={"BATT_ARM_VOLT": 12.9}, wait_armable=False)
def test_a_refused_arming_says_why(sitl):
    c = sitl.mavlink()
    c.sleep(1.0)                                   # past the estimator's boot
    with pytest.raises(SitlError, match=r"arming refused: MAV_RESULT_\w+ \(PreArm: battery .* below BATT_ARM_VOLT"):
        c.arm()
    assert c.armed is False


def test_take_off_and_land_writes_a_report(sitl):
    c = sitl.mavlink()
    alt = c.takeoff(3.0)
    assert 2.5 <= alt <= 3.5
    c.set_mode("LAND")
    c.wait_landed(timeout=60)
    assert c.armed is False
    assert any("Disarming" in t for _, _, t in c.texts)
    report = sitl.report()
    assert report["landed"] and report["disarmed"] and report["duration_s"] > 3


def test_tcp_start_retries_on_a_port_taken_meanwhile(tmp_path, monkeypatch):
    """Another process takes the TCP port between the kit's choice and the vehicle's bind: the vehicle
    exits at once and the kit starts it again on another port."""
    taken = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    taken.bind(("127.0.0.1", 0))
    taken.listen(1)
    ports = [taken.getsockname()[1]]
    real = kit_vehicle.free_port
    monkeypatch.setattr(kit_vehicle, "free_port", lambda kind=socket.SOCK_DGRAM: ports.pop(0) if ports else real(kind))
    try:
        with SitlVehicle(tmp_path, tcp=True) as v:
            assert v.tcp_port != taken.getsockname()[1]
            conn = mavutil.mavlink_connection(v.tcp_url, source_system=254)
            try:
                assert conn.wait_heartbeat(timeout=10) is not None
            finally:
                conn.close()
    finally:
        taken.close()


def test_two_vehicles_at_once(sitl_factory):
    a, b = sitl_factory(), sitl_factory(controller="pid")
    assert a.url != b.url and a.state_dir != b.state_dir
    assert a.client().sim_time is not None and b.client().sim_time is not None
    assert a.alive and b.alive


def test_tcp_url_without_tcp_says_how(sitl):
    with pytest.raises(SitlError, match="tcp=True"):
        _ = sitl.tcp_url


def test_the_kits_client_offers_the_pymavlink_connection(sitl):
    """What a pymavlink user writes works on ``sitl.mavlink()``: ``wait_heartbeat()``,
    ``mav.command_long_send(...)``, ``recv_match(...)``, ``messages``, the connection's own senders; and
    what they read that way still updates the kit's state (mode, texts)."""
    gcs = sitl.mavlink()
    hb = gcs.wait_heartbeat()                                      # pymavlink's signature
    assert hb.get_type() == "HEARTBEAT" and hb.get_srcSystem() == gcs.target_system == 1
    assert gcs.wait_heartbeat(timeout=5).get_srcSystem() == 1
    gcs.mav.command_long_send(gcs.target_system, gcs.target_component, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE,
                              0, mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=10,
                         condition=f"COMMAND_ACK.command=={mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE}")
    assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert gcs.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=10) is not None
    assert gcs.messages["HEARTBEAT"].get_srcSystem() == 1              # pymavlink's last-of-each-type
    gcs.param_fetch_one("RTL_ALT")                                    # a connection method that sends
    pv = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=10, condition='PARAM_VALUE.param_id=="RTL_ALT"')
    assert pv is not None and pv.param_value == gcs.get_param("RTL_ALT")
    # a mode change read with recv_match only: the kit's state follows (the connection's message hook)
    gcs.mav.command_long_send(gcs.target_system, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                              mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 0, 0, 0, 0, 0)   # GUIDED
    assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=10, condition="HEARTBEAT.custom_mode==4")
    assert gcs.mode == "GUIDED"
    n = len(gcs.texts)
    gcs.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert gcs.recv_match(type="STATUSTEXT", blocking=True, timeout=10) is not None
    assert len(gcs.texts) > n                                          # the kit saw the text the user read
    with pytest.raises(AttributeError, match="GroundClient"):
        gcs.no_such_thing
