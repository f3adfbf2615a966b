"""What a ground-station developer's own test file looks like (no conftest needed: ``pip install
slung-sitl`` registers the pytest plugin). Run it with

    pytest examples/test_my_ground_station.py            # or -n 2 with pytest-xdist

Each test gets its own vehicle (``slung-sitl run`` on free ports, state in the test's tmp_path),
configured by the ``sitl`` marker and stopped after the test. Waits count simulated seconds.
"""
from __future__ import annotations

import pytest
from pymavlink import mavutil

from slung_sitl.testing import SitlError

pytestmark = pytest.mark.sitl(speedup="max")   # for every test here; a test's own marker adds to it

PLAN = """\
name: one sample west of home
transit_alt_m: 6
samples:
  - {east_m: -45, north_m: 0, volume_ml: 150}
return: rtl
"""


def test_my_client_sees_an_arducopter(sitl):
    """Your own pymavlink code against ``sitl.url``."""
    conn = mavutil.mavlink_connection(sitl.url, source_system=254)
    try:
        hb = conn.wait_heartbeat(timeout=10)
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
    finally:
        conn.close()


def test_take_off_hover_and_land(sitl):
    gcs = sitl.mavlink()                 # the kit's client, beating as a GCS
    gcs.takeoff(5.0)
    gcs.sleep(10.0)                      # ten simulated seconds, whatever the speed-up
    assert 4.5 < gcs.relative_alt < 5.5
    gcs.set_mode("LAND")
    gcs.wait_landed(timeout=60)
    report = sitl.report()
    assert report["landed"] and report["disarmed"]
    assert report["final_distance_from_home_m"] < 1.0


@pytest.mark.sitl(params={"RTL_ALT": 1200})   # cm, as in ArduCopter
def test_rtl_climbs_to_rtl_alt_first(sitl):
    gcs = sitl.mavlink()
    gcs.takeoff(4.0)
    gcs.fly_to(20.0, 0.0, 4.0)
    gcs.set_mode("RTL")
    gcs.wait_altitude(11.5, 12.5, timeout=30)
    gcs.wait_landed(timeout=120)


def test_a_sampling_mission_from_a_plan(sitl, tmp_path):
    plan = tmp_path / "plan.yaml"
    plan.write_text(PLAN)
    gcs = sitl.mavlink()
    gcs.upload_mission(plan)
    gcs.start_mission()
    gcs.wait_statustext(r"SAMPLE \d+: fill", timeout=120)
    done = gcs.wait_statustext(r"SAMPLE \d+: done", timeout=300)
    assert "(filled)" in done
    gcs.wait_landed(timeout=300)
    assert sitl.report()["samples"][0]["volume_ml"] >= 145


def test_a_refused_parameter_says_why(sitl):
    gcs = sitl.mavlink()
    with pytest.raises(SitlError, match="WPNAV_SPEED"):
        gcs.set_param("WPNAV_SPEED", 99999)       # out of range: the vehicle keeps its value
    assert gcs.get_param("WPNAV_SPEED") == 300


@pytest.mark.sitl(tcp=True)
def test_tcp_like_sitl_5760(sitl):
    conn = mavutil.mavlink_connection(sitl.tcp_url, source_system=254)
    try:
        assert conn.wait_heartbeat(timeout=10) is not None
    finally:
        conn.close()
