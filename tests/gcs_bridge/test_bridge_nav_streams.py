"""The telemetry QGC and others read beside ArduCopter's basics: RC_CHANNELS (SITL's receiver without a
transmitter), NAV_CONTROLLER_OUTPUT, WIND (the simulated wind at the vehicle), and on request only
ATTITUDE_TARGET and HIGHRES_IMU, built from the real vehicle behind the router (clocks fired by hand),
decoded by pymavlink, rates in simulated time and units checked against the vehicle's own state."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from conftest import MemGcs
from gcs_bridge import telemetry as T
from gcs_bridge.core import MavlinkCore

WIND_EAST = 3.0     # m/s, the air moving towards the east: a wind from the west


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """2 s on the ground, a take-off to 4 m, 4 s towards a point 12 m north, ATTITUDE_TARGET and
    HIGHRES_IMU asked for at 10 Hz and 5 Hz; a steady wind from the west."""
    d = tmp_path_factory.mktemp("nav")
    cfg = d / "wind.yaml"
    cfg.write_text(f"environment:\n  wind: {{speed: {WIND_EAST}, azimuth_deg: 0, polar_deg: 90}}\n")
    v = build_vehicle(config_path=str(cfg), controller="pid", state_dir=d)
    gcs = MemGcs(MavlinkCore(v, sysid=1, origin=v.origin), v)
    for mid, hz in ((mav.MAVLINK_MSG_ID_ATTITUDE_TARGET, 10), (mav.MAVLINK_MSG_ID_HIGHRES_IMU, 5)):
        assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 1e6 / hz).result == mav.MAV_RESULT_ACCEPTED
    gcs.pending.clear()
    ground = gcs.step(0.02, 100)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    climb = gcs.step(0.02, 400)
    h = v.home
    assert v.set_position_target(PositionTarget(pos_enu=(h[0], h[1] + 12.0, h[2] + 4.0))).ok
    leg = []
    for _ in range(60):                              # each message with the snapshot it was built from
        leg += [(m, v.telemetry()) for m in gcs.step(0.02)]
    return dict(v=v, ground=ground, climb=climb, leg=leg)


def _of(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def test_rc_channels_carry_sitls_idle_receiver(flight):
    rc = _of(flight["ground"], "RC_CHANNELS")
    assert 3 <= len(rc) <= 5                                            # 2 Hz of sim time by default, 2 s
    m = rc[-1]
    assert m.chancount == 16 and m.rssi == 255                         # no RSSI source: "unknown"
    raw = [getattr(m, f"chan{i}_raw") for i in range(1, 19)]
    assert raw[:8] == [1500, 1500, 1000, 1500, 1800, 1000, 1000, 1800] and raw[8:] == [0] * 10


def test_nav_controller_output_points_at_the_target(flight):
    leg = [(m, tel) for m, tel in flight["leg"] if m.get_type() == "NAV_CONTROLLER_OUTPUT"]
    assert 2 <= len(leg) <= 3                                           # 2 Hz (EXTENDED_STATUS), 1.2 s
    for m, tel in leg:
        target = tel.nav_target_enu
        dist = math.hypot(target[0] - tel.pos_enu[0], target[1] - tel.pos_enu[1])
        assert m.wp_dist == round(dist) and m.wp_dist >= 8                  # m, horizontal
        assert m.target_bearing in (359, 0, 1)                               # deg: due north
        assert abs(m.alt_error) < 0.5 and abs(m.xtrack_error) < 0.5         # m
        assert m.nav_pitch < -1.0                                            # deg: nose down, accelerating north
        assert abs(m.nav_bearing - round(math.degrees(math.pi / 2 - tel.attitude_target[2]))) <= 1
    # on the ground, idle: no navigation target
    idle = _of(flight["ground"], "NAV_CONTROLLER_OUTPUT")[-1]
    assert (idle.wp_dist, idle.target_bearing, idle.xtrack_error) == (0, 0, 0.0)


def test_wind_reports_where_the_simulated_wind_comes_from(flight):
    w = _of(flight["ground"], "WIND")
    assert 1 <= len(w) <= 3                                             # 1 Hz (EXTRA3)
    m = w[-1]
    assert m.direction == pytest.approx(-90.0, abs=0.01)               # deg: from the west (ArduCopter: -180..180)
    assert m.speed == pytest.approx(WIND_EAST, abs=1e-4) and m.speed_z == pytest.approx(0.0, abs=1e-6)


def test_attitude_target_on_request_is_the_desired_attitude(flight):
    at = _of(flight["climb"], "ATTITUDE_TARGET")
    assert 75 <= len(at) <= 85                                          # 10 Hz asked, 8 s
    leg = [(m, tel) for m, tel in flight["leg"] if m.get_type() == "ATTITUDE_TARGET"]
    assert leg
    for m, tel in leg:
        q = m.q
        assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-5)
        roll, pitch, _ = (math.atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] ** 2 + q[2] ** 2)),
                          math.asin(max(-1.0, min(1.0, 2 * (q[0] * q[2] - q[3] * q[1])))), None)
        assert pitch == pytest.approx(-tel.attitude_target[1], abs=1e-4)   # NED pitch = -theta (ENU)
        assert roll == pytest.approx(tel.attitude_target[0], abs=1e-4)
        assert m.type_mask == T.ATTITUDE_TARGET_RATES_IGNORED and 0.0 < m.thrust < 1.0
    assert min(m.q[2] for m, _ in leg) < -0.01                          # pitched down towards the target


def test_highres_imu_on_request_in_si(flight):
    hi = _of(flight["ground"], "HIGHRES_IMU")
    assert 9 <= len(hi) <= 11                                           # 5 Hz asked, 2 s
    m = hi[-1]
    assert m.zacc == pytest.approx(-9.8, abs=0.2) and abs(m.xacc) < 0.2   # m/s/s FRD: specific force at rest
    assert max(abs(m.xgyro), abs(m.ygyro), abs(m.zgyro)) < 0.05           # rad/s
    assert math.hypot(m.xmag, m.ymag, m.zmag) == pytest.approx(math.hypot(0.2, 0.43), rel=1e-3)   # gauss
    assert m.pressure_alt == pytest.approx(25.0, abs=0.5) and 1009 < m.abs_pressure < 1011   # m AMSL, hPa
    assert abs(m.diff_pressure) < 0.1 and m.fields_updated == T.HIGHRES_IMU_FIELDS


def test_the_new_streams_in_arducopters_groups_and_off_by_default():
    groups = {name: sid for sid, names in T.STREAM_GROUPS.items() for name in names}
    assert groups["RC_CHANNELS"] == mav.MAV_DATA_STREAM_RC_CHANNELS
    assert groups["NAV_CONTROLLER_OUTPUT"] == mav.MAV_DATA_STREAM_EXTENDED_STATUS
    assert groups["WIND"] == mav.MAV_DATA_STREAM_EXTRA3
    assert "ATTITUDE_TARGET" not in groups and "HIGHRES_IMU" not in groups       # (ArduCopter: on request only)
    assert T.DEFAULT_RATES_HZ["ATTITUDE_TARGET"] == T.DEFAULT_RATES_HZ["HIGHRES_IMU"] == 0.0


def test_rc_channels_follow_a_request_data_stream_of_their_group(tmp_path):
    v = build_vehicle(state_dir=tmp_path)
    gcs = MemGcs(MavlinkCore(v, sysid=1, origin=v.origin), v)
    gcs.send(gcs.mav.request_data_stream_encode(1, 1, mav.MAV_DATA_STREAM_RC_CHANNELS, 10, 1))
    gcs.pending.clear()
    got = gcs.step(0.02, 100)
    assert 19 <= len(_of(got, "RC_CHANNELS")) <= 21 and 19 <= len(_of(got, "SERVO_OUTPUT_RAW")) <= 21
