"""GUIDED position targets: masks, frames, NED -> ENU, body offsets; through the router, then the
service alone."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import Mode
from conftest import as_received, drained
from gcs_bridge.position_targets import PositionTargetService

ONLY_POS = 0b0000_1111_1111_1000
ONLY_VEL = 0b0000_1111_1100_0111


def test_position_targets(gcs, vehicle):
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    only_pos = 0b0000_1111_1111_1000
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, only_pos,
                                                          10.0, 5.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step()
    t = vehicle.calls[-1][1]
    assert t.pos_enu == (5.0, 10.0, 3.0) and t.vel_enu is None and t.yaw is None and t.yaw_rate is None
    only_vel_yaw = 0b0000_1001_1100_0111
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, only_vel_yaw,
                                                          0, 0, 0, 1.0, 2.0, -0.5, 0, 0, 0, 0.0, 0))
    gcs.step()
    t = vehicle.calls[-1][1]
    assert t.pos_enu is None and t.vel_enu == (2.0, 1.0, 0.5)
    assert t.yaw == pytest.approx(math.pi / 2) and t.yaw_rate is None
    lat, lon, _ = vehicle.origin.to_geodetic(-7.0, 8.0, 0.0)
    gcs.send(gcs.mav.set_position_target_global_int_encode(
        0, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_pos, round(lat * 1e7), round(lon * 1e7), 4.0,
        0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step()
    t = vehicle.calls[-1][1]
    assert t.pos_enu == pytest.approx((-7.0, 8.0, 4.0), abs=0.02)
    n = len(vehicle.calls)
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, only_pos,
                                                          float("nan"), 5.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.send(gcs.mav.set_position_target_global_int_encode(
        0, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_pos, 950000000, 0, 4.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.step()
    assert len(vehicle.calls) == n  # NaN / out-of-range targets dropped


# ------------------------------------------------------------------------------ the service alone
@pytest.fixture
def targets(vehicle, outbox, snapshot):
    vehicle.mode = Mode.GUIDED
    return PositionTargetService(vehicle, outbox, snapshot, vehicle.origin)


def _local(gcs_enc, frame, mask, x=0.0, y=0.0, z=0.0, vx=0.0, vy=0.0, vz=0.0, yaw=0.0, yaw_rate=0.0):
    return as_received(gcs_enc.set_position_target_local_ned_encode(0, 1, 1, frame, mask, x, y, z, vx, vy, vz,
                                                                   0, 0, 0, yaw, yaw_rate))


def _targets(vehicle):
    return [c[1] for c in vehicle.calls if c[0] == "set_position_target"]


def test_body_frames_rotate_by_the_heading_and_offset_from_the_vehicle(targets, vehicle, gcs_enc):
    vehicle.pos = [1.0, 2.0, 3.0]
    vehicle.psi = 0.0                      # facing east (ENU yaw from East): forward = +E, right = -N
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_BODY_OFFSET_NED, ONLY_POS, 2.0, 1.0, -1.0), "gcs", 0, 0)
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_LOCAL_OFFSET_NED, ONLY_POS, 2.0, 1.0, -1.0), "gcs", 0, 0)
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_BODY_NED, ONLY_VEL, vx=1.0, vy=0.0, vz=0.5), "gcs", 0, 0)
    body, offset, vel = _targets(vehicle)
    assert body.pos_enu == pytest.approx((3.0, 1.0, 4.0))
    assert offset.pos_enu == pytest.approx((2.0, 4.0, 4.0))   # NED offset: north 2, east 1, up 1
    assert vel.pos_enu is None and vel.vel_enu == pytest.approx((1.0, 0.0, -0.5))


def test_partial_masks_unknown_frames_and_empty_targets_are_dropped(targets, vehicle, gcs_enc):
    partial = 0b0000_1111_1111_1001        # x ignored, y and z used
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_LOCAL_NED, partial, 1, 2, 3), "gcs", 0, 0)
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_GLOBAL, ONLY_POS, 1, 2, 3), "gcs", 0, 0)
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1111), "gcs", 0, 0)
    targets.on_global_int(as_received(gcs_enc.set_position_target_global_int_encode(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, ONLY_POS, 0, 0, 5.0, 0, 0, 0, 0, 0, 0, 0, 0)), "gcs", 0, 0)
    assert _targets(vehicle) == []
    # yaw alone is a target
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_LOCAL_NED, 0b0000_1001_1111_1111, yaw=math.pi / 2), "gcs", 0, 0)
    t, = _targets(vehicle)
    assert t.pos_enu is None and t.vel_enu is None and t.yaw == pytest.approx(0.0, abs=1e-6)  # float32 on the wire


def test_global_altitudes_amsl_and_above_home(targets, vehicle, gcs_enc):
    vehicle.home = (0.0, 0.0, 2.0)
    lat, lon, _ = vehicle.origin.to_geodetic(5.0, -3.0, 0.0)
    for frame, alt in ((mav.MAV_FRAME_GLOBAL_INT, vehicle.origin.alt0 + 10.0), (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 10.0)):
        targets.on_global_int(as_received(gcs_enc.set_position_target_global_int_encode(
            0, 1, 1, frame, ONLY_POS, round(lat * 1e7), round(lon * 1e7), alt, 0, 0, 0, 0, 0, 0, 0, 0)), "gcs", 0, 0)
    amsl, rel = _targets(vehicle)
    assert amsl.pos_enu == pytest.approx((5.0, -3.0, 10.0), abs=0.02)
    assert rel.pos_enu == pytest.approx((5.0, -3.0, 12.0), abs=0.02)


def test_a_refused_target_says_why_to_its_sender(targets, vehicle, outbox, gcs_enc):
    vehicle.mode = Mode.LOITER
    targets.on_local_ned(_local(gcs_enc, mav.MAV_FRAME_LOCAL_NED, ONLY_POS, 1, 2, -3), "gcs", 0, 0)
    (peer, st), = drained(outbox)
    assert peer == "gcs" and st.get_type() == "STATUSTEXT" and "not GUIDED" in st.text
    assert st.severity == mav.MAV_SEVERITY_WARNING


def test_guided_goto_mission_item_current_2(gcs, vehicle):
    """ArduPilot's guided "go to" (dronekit's simple_goto): a MISSION_ITEM with current = 2 outside an
    upload flies there in GUIDED and is answered by MISSION_ACK; the stored mission is not touched."""
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    before = list(vehicle.mission)
    lat, lon, _ = vehicle.origin.to_geodetic(6.0, -4.0, 0.0)
    gcs.send(gcs.mav.mission_item_encode(0, 0, 0, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_WAYPOINT,
                                         2, 0, 0, 0, 0, 0, lat, lon, 3.0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    t = vehicle.calls[-1][1]
    # float32 degrees (MISSION_ITEM) resolve about 0.5 m here
    assert t.pos_enu == pytest.approx((6.0, -4.0, 3.0), abs=0.5) and vehicle.mission == before
    gcs.send(gcs.mav.mission_item_int_encode(0, 0, 0, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_NAV_WAYPOINT,
                                             3, 0, 0, 0, 0, 0, 0, 0, 7.5))      # current 3: altitude only
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert vehicle.calls[-1][1].pos_enu[2] == pytest.approx(7.5)
    gcs.send(gcs.mav.mission_item_encode(0, 0, 0, mav.MAV_FRAME_LOCAL_NED, mav.MAV_CMD_NAV_WAYPOINT,
                                         2, 0, 0, 0, 0, 0, 1.0, 1.0, 3.0))
    assert gcs.wait_type("MISSION_ACK").type == mav.MAV_MISSION_UNSUPPORTED_FRAME


def _q_ned(roll, pitch, yaw):
    from gcs_bridge.convert import quat_from_euler
    return list(quat_from_euler(roll, pitch, yaw))


def test_attitude_target_becomes_roll_pitch_yaw_and_thrust(gcs, vehicle):
    """SET_ATTITUDE_TARGET as MAVSDK's offboard attitude sends it (body rates ignored): the NED quaternion
    as ENU roll/pitch/yaw, the thrust as sent (the vehicle reads it as ArduCopter's climb rate)."""
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    rates_ignored = 0b0000_0111
    gcs.send(gcs.mav.set_attitude_target_encode(0, 1, 1, rates_ignored, _q_ned(math.radians(30), math.radians(10), 0.0),
                                                0, 0, 0, 0.7))
    gcs.step()
    name, t = vehicle.calls[-1]
    assert name == "set_attitude_target"
    assert (t.phi, t.theta, t.psi) == pytest.approx((math.radians(30), -math.radians(10), math.pi / 2))  # north
    assert t.thrust == pytest.approx(0.7) and t.yaw_rate is None


@pytest.mark.parametrize("mask, q, why", [
    (0b0100_0111, [1, 0, 0, 0], "thrust ignored"),
    (0b0000_0111, [0.5, 0, 0, 0], "not of unit length"),
    (0b0000_0111, [float("nan"), 0, 0, 0], "not of unit length"),
    (0b0000_0011, [1, 0, 0, 0], "body rates given in part"),
    (0b1000_0000, [1, 0, 0, 0], "only body rates"),
])
def test_an_ill_defined_attitude_target_holds_where_it_is_and_says_why(gcs, vehicle, mask, q, why):
    """As ArduCopter, which re-initialises GUIDED (the vehicle holds) for such a target."""
    gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    vehicle.pos = [1.0, 2.0, 3.0]
    gcs.step(advance_sim=False)                  # (the next poll's snapshot has it)
    n = len(gcs.received)
    gcs.send(gcs.mav.set_attitude_target_encode(0, 1, 1, mask, q, 0, 0, 0, 0.5))
    gcs.step()
    name, t = vehicle.calls[-1]
    assert name == "set_position_target" and t.pos_enu == (1.0, 2.0, 3.0)
    assert any(why in t for t in gcs.texts(n))
