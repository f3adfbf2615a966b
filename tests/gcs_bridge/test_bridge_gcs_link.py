"""The GCS link watchdog: GCS heartbeats counted in wall time, lost once, regained; through the router,
then the service alone with the wall clock fired by hand."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import as_received, drained
from gcs_bridge.gcs_link import GcsLinkWatchdog
from gcs_bridge.identity import VERSION_TEXT


def test_gcs_heartbeat_loss_counts_wall_time(gcs, vehicle):
    gcs.step(0.1, 10)
    assert vehicle.gcs_lost == 0  # never saw a GCS: no failsafe
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert vehicle.gcs_beats == [255]
    st = gcs.wait_type("STATUSTEXT", timeout=0.2)
    assert st is not None and "ArduCopter" in st.text
    # sim time racing ahead (speed-up) does not trip it ...
    for _ in range(10):
        vehicle.advance(10.0)
        gcs.step(0.1, advance_sim=False)
    assert vehicle.gcs_lost == 0
    # ... but FS_GCS_TIMEOUT (5 s) of wall time without a heartbeat does, once
    gcs.step(0.5, 10, advance_sim=False)
    assert vehicle.gcs_lost == 1
    gcs.step(0.5, 10, advance_sim=False)
    assert vehicle.gcs_lost == 1
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert not gcs.core.gcs_link_lost


def test_non_gcs_heartbeat_not_counted(gcs, vehicle):
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert vehicle.gcs_beats == []


# ------------------------------------------------------------------------------ the service alone
@pytest.fixture
def watchdog(vehicle, outbox):
    return GcsLinkWatchdog(vehicle, outbox)


def _beat(gcs_enc, sysid=255, type_=mav.MAV_TYPE_GCS):
    return as_received(gcs_enc.heartbeat_encode(type_, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0), sysid)


def test_each_gcs_is_greeted_once_per_link(watchdog, outbox, gcs_enc):
    for peer, sysid in (("a", 255), ("a", 255), ("a", 254), ("b", 255)):
        watchdog.on_heartbeat(_beat(gcs_enc, sysid), peer, 10.0, 0.0)
    greetings = [(p, m.text) for p, m in drained(outbox)]
    assert greetings == [("a", VERSION_TEXT), ("a", VERSION_TEXT), ("b", VERSION_TEXT)]
    watchdog.forget("a")                       # the router dropped the peer: greeted when it returns
    watchdog.on_heartbeat(_beat(gcs_enc), "a", 11.0, 0.0)
    assert [p for p, _ in drained(outbox)] == ["a"]


def test_timeout_follows_fs_gcs_timeout_in_wall_time(watchdog, vehicle, gcs_enc):
    vehicle.params.set("FS_GCS_TIMEOUT", 2.0, persist=False)
    watchdog.on_heartbeat(_beat(gcs_enc), "a", 100.0, 0.0)
    watchdog.poll(101.9, 5000.0)               # sim time is irrelevant
    assert vehicle.gcs_lost == 0 and not watchdog.lost
    watchdog.poll(102.1, 5000.0)
    watchdog.poll(150.0, 5000.0)
    assert vehicle.gcs_lost == 1 and watchdog.lost          # once
    watchdog.on_heartbeat(_beat(gcs_enc, type_=mav.MAV_TYPE_QUADROTOR), "a", 150.0, 0.0)
    assert watchdog.lost                       # another vehicle's heartbeat does not regain it
    watchdog.on_heartbeat(_beat(gcs_enc), "a", 151.0, 0.0)
    assert not watchdog.lost and vehicle.gcs_beats == [255, 255]
    watchdog.poll(153.5, 0.0)
    assert vehicle.gcs_lost == 2               # lost again after being regained
