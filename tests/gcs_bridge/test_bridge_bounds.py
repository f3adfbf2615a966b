"""A flight controller's sanity checks (mission.bounds), on the real vehicle behind the router: every
altitude, position, speed and home in commands, position targets and mission items is finite and
inside the envelope, else DENIED / MAV_MISSION_INVALID_PARAMx with a STATUSTEXT saying which and why;
no sequence of accepted commands climbs or flies away without limit.

Issue 10, hole 1 ("absurd altitudes are flown": DO_SET_HOME 1e30 ACKed and RTL then climbing without
limit; DO_REPOSITION 1e30 / -1e9 / 1,000 km accepted; DO_CHANGE_SPEED -1e30 ACKed) and hole 7
(a pre-empted upload never told). Each test here fails on the old main."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from conftest import MemGcs
from fakes import FakeVehicle
from gcs_bridge.core import MavlinkCore
from mission import bounds

DENIED, ACCEPTED = mav.MAV_RESULT_DENIED, mav.MAV_RESULT_ACCEPTED


@pytest.fixture(scope="module")
def flying():
    """A real vehicle hovering 5 m up in GUIDED, and a GCS talking to it in memory."""
    v = build_vehicle(seed=0, sensors="ideal")
    core = MavlinkCore(v, sysid=1, origin=v.origin)
    gcs = MemGcs(core, v)
    while not v.prearm_ok():
        v.advance(0.1)
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4).result == ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == ACCEPTED
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5).result == ACCEPTED
    v.advance(12.0)
    assert abs(v.telemetry().pos_enu[2] - v.home[2] - 5.0) < 0.5
    return v, gcs


def _reason(gcs):
    """The STATUSTEXTs received since the last call (the refusal's reason among them)."""
    texts = [m.text for m in gcs.received if m.get_type() == "STATUSTEXT"]
    gcs.received.clear()
    return " | ".join(texts)


def lat_lon(v, east=0.0, north=0.0):
    lat, lon, _ = v.origin.to_geodetic(east, north, 0.0)
    return lat, lon


@pytest.mark.parametrize("alt", [1e30, -1e9, float("inf")])
def test_reposition_to_an_absurd_altitude_is_denied_with_the_reason(flying, alt):
    v, gcs = flying
    lat, lon = lat_lon(v)
    ack = gcs.command(mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, float("nan"), lat, lon, alt)
    assert ack.result == DENIED
    assert "altitude" in _reason(gcs) or "finite" in _reason(gcs)
    assert v.mode == Mode.GUIDED and abs(v.shaper.goal[2] - v.home[2] - 5.0) < 0.5


def test_reposition_1000_km_away_is_denied(flying):
    v, gcs = flying
    lat, lon = lat_lon(v, north=1_000_000.0)
    ack = gcs.command(mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, float("nan"), lat, lon, 5)
    assert ack.result == DENIED and "km from the EKF origin" in _reason(gcs)
    lat, lon = lat_lon(v, north=30.0)                      # a sane one is flown
    assert gcs.command(mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, float("nan"), lat, lon, 5).result == ACCEPTED
    assert abs(v.shaper.goal[1] - 30.0) < 0.5


def test_change_speed_refuses_nonsense_and_keeps_minus_one_as_no_change(flying):
    v, gcs = flying
    before = v.speed_override
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, -1e30).result == DENIED
    assert "-1e+30 m/s must be > 0" in _reason(gcs) and v.speed_override == before
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 1e30).result == DENIED
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, -1).result == ACCEPTED and v.speed_override == before
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 4).result == ACCEPTED and v.speed_override == 4.0


def test_set_home_absurd_altitude_is_denied_so_rtl_stays_bounded(flying):
    v, gcs = flying
    home = v.home
    lat, lon = lat_lon(v)
    ack = gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, 1e30)
    assert ack.result == DENIED and "home altitude" in _reason(gcs) and v.home == home
    lat, lon = lat_lon(v, east=1e6)
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, v.origin.alt0).result == DENIED
    assert v.home == home


def test_position_targets_outside_the_envelope_are_refused_with_a_statustext(flying):
    v, gcs = flying
    goal = tuple(v.shaper.goal)
    ignore_vel = (mav.POSITION_TARGET_TYPEMASK_VX_IGNORE | mav.POSITION_TARGET_TYPEMASK_VY_IGNORE
                  | mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE | mav.POSITION_TARGET_TYPEMASK_AX_IGNORE
                  | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                  | mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE | mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, ignore_vel,
                                                          0, 0, -1e6, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step(0.05)
    assert tuple(v.shaper.goal) == goal and "target refused" in _reason(gcs)
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, ignore_vel,
                                                          5e7, 0, -5, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step(0.05)
    assert tuple(v.shaper.goal) == goal and "km from the EKF origin" in _reason(gcs)


def test_velocity_targets_above_the_speed_limit_are_refused(flying):
    v, gcs = flying
    r = v.set_position_target(PositionTarget(vel_enu=(1e3, 0.0, 0.0)))
    assert not r.ok and "exceeds" in r.reason


def test_a_velocity_target_stops_at_the_ceiling(flying, monkeypatch):
    """A climb at 3 m/s held forever ends at the envelope's ceiling (lowered here to 12 m so the
    test is short; the rule is the same at ALT_LIMIT_M)."""
    v, gcs = flying
    monkeypatch.setattr(bounds, "ALT_LIMIT_M", 12.0)
    assert v.set_position_target(PositionTarget(vel_enu=(0.0, 0.0, 3.0))).ok
    top = 0.0
    for _ in range(25):
        v.advance(1.0)
        top = max(top, v.telemetry().pos_enu[2] - v.home[2])
    assert 10.0 < top < 13.0 and v.shaper.vel_goal is None
    assert v.rtl().ok
    v.advance(0.2)
    assert v.shaper.goal[2] - v.home[2] <= 12.0 + 1e-9          # the RTL climb is bounded as well


def test_a_second_gcs_cannot_preempt_an_upload_in_progress():
    """Hole 7, as ArduPilot closes it: a second GCS's MISSION_COUNT during an upload is DENIED with the
    reason (before: it replaced the upload and each retrying GCS cancelled the other's); the first
    upload goes on."""
    v = FakeVehicle()
    core = MavlinkCore(v, sysid=1, origin=v.origin)
    a = MemGcs(core, v, sysid=255, peer="a")
    b = MemGcs(core, v, sysid=254, peer="b")
    a.send(a.mav.mission_count_encode(1, 1, 3, 0))
    assert a.wait_type("MISSION_REQUEST", seq=0) is not None
    b.send(b.mav.mission_count_encode(1, 1, 2, 0))
    assert b.wait_type("MISSION_ACK").type == mav.MAV_MISSION_DENIED
    assert "upload from system 255/190 is in progress" in "".join(m.text for m in b.received if m.get_type() == "STATUSTEXT")
    a.step(0.05)
    assert not [m for m in a.received if m.get_type() == "MISSION_ACK"]


def _upload(gcs, items):
    gcs.send(gcs.mav.mission_count_encode(1, 1, len(items), 0))
    for seq, (cmd, lat, lon, alt) in enumerate(items):
        req = gcs.wait_type("MISSION_REQUEST", seq=seq)
        if req is None:
            break
        gcs.send(gcs.mav.mission_item_int_encode(1, 1, seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
                                                 0, 0, 0, 0, int(lat * 1e7), int(lon * 1e7), alt, 0))
    return gcs.wait_type("MISSION_ACK")


@pytest.mark.parametrize("where, alt, result", [
    ((0.0, 0.0), 1e30, mav.MAV_MISSION_INVALID_PARAM7),
    ((0.0, 0.0), -1e9, mav.MAV_MISSION_INVALID_PARAM7),
    ((0.0, 1_000_000.0), 10.0, mav.MAV_MISSION_INVALID_PARAM5_X),
])
def test_mission_items_outside_the_envelope_are_refused_naming_the_field(where, alt, result):
    v = build_vehicle(seed=0, sensors="ideal")
    gcs = MemGcs(MavlinkCore(v, sysid=1, origin=v.origin), v)
    hlat, hlon = lat_lon(v)
    lat, lon = lat_lon(v, *where)
    ack = _upload(gcs, [(16, hlat, hlon, 0), (22, hlat, hlon, 5), (16, lat, lon, alt)])
    assert ack is not None and ack.type == result
    assert v.get_mission() == [] and "item 2" in _reason(gcs)


def test_reposition_to_an_impossible_latitude_is_denied_not_taken_as_here(flying):
    """Issue 30, part 9: COMMAND_INT DO_REPOSITION with x = INT32_MIN (latitude -214.7 deg) was
    ACCEPTED as "the current position"."""
    v, gcs = flying
    goal = tuple(v.shaper.goal)
    for x, y, bad in ((-2 ** 31, 0, "latitude -214.7483648"), (-2 ** 31 + 7, 85455938, "latitude -214.7483641"),
                      (473977419, 2 ** 31 - 2, "longitude 214.7483646")):
        gcs.send(gcs.mav.command_int_encode(1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION,
                                            0, 0, -1, 1, 0, float("nan"), x, y, 5))
        ack = gcs.wait_type("COMMAND_ACK", command=mav.MAV_CMD_DO_REPOSITION)
        why = _reason(gcs)
        assert ack.result == DENIED and f"DO_REPOSITION: {bad} is outside" in why, why
    assert tuple(v.shaper.goal) == goal


def test_a_message_interval_beyond_a_minute_is_a_minute_and_reported(flying):
    """Issue 30, part 9: SET_MESSAGE_INTERVAL(30, 1e30 us) was ACCEPTED, and GET_MESSAGE_INTERVAL was then
    ACKed without a MESSAGE_INTERVAL (the int32 overflowed in the encoder). ArduPilot clamps it to 60 s."""
    v, gcs = flying
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 1e30).result == ACCEPTED
    assert gcs.command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, 30).result == ACCEPTED
    mi = gcs.wait_type("MESSAGE_INTERVAL", message_id=30)
    assert mi is not None and mi.interval_us == 60_000_000
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 0).result == ACCEPTED    # back to the default
