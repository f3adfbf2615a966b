"""The commands beyond flying to targets, flown with the whole vehicle (autopilot.sitl.build_vehicle, sim
time): CONDITION_YAW turns at its rate the way asked, a region of interest pulls the nose round, the
gripper really lets the canister go, GUIDED flies attitude targets as ArduCopter's angle control, AUTO_RTL
lands through the mission's landing sequence and the mission's DO items act on the vehicle."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.interface import AttitudeTarget, PositionTarget
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from mission.items import Cmd, Frame, MissionItem
from mission.nav import YawRequest
from physics.geometry import wrap_pi

M = Frame.MISSION


def _texts(v):
    return [e.text for e in v.drain_events() if e.kind == "statustext"]


def _hover(alt=5.0, controller="pid"):
    v = build_vehicle(controller=controller, seed=1)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(alt).ok
    for _ in range(40):
        v.advance(0.5)
        if v.flight.phase == "hold":
            break
    assert v.flight.phase == "hold"
    v.advance(3.0)
    v.drain_events()
    return v


def _yaw(v):
    return float(v.estimate.euler[2])


def test_condition_yaw_turns_at_its_rate_the_way_asked():
    v = _hover()
    psi0 = _yaw(v)
    req = YawRequest.from_condition_yaw(180.0, 20.0, 1, 0)     # to south, 20 deg/s, clockwise
    assert v.set_yaw(*req).ok
    v.advance(2.0)
    turned = wrap_pi(_yaw(v) - psi0)
    assert -math.radians(50) < turned < -math.radians(25)       # clockwise (negative), ~40 deg in 2 s
    v.advance(12.0)
    assert abs(wrap_pi(_yaw(v) - (-math.pi / 2))) < math.radians(3)    # south: psi -90 deg
    assert v.heading is None                                   # the turn is over: the yaw is held
    # anticlockwise all the way round to a heading just clockwise of the present one
    psi1 = _yaw(v)
    v.set_yaw(*YawRequest.from_condition_yaw(190.0, 0.0, -1, 0))   # 10 deg clockwise, asked anticlockwise
    v.advance(2.0)
    assert math.radians(60) < wrap_pi(_yaw(v) - psi1) < math.radians(125)   # anticlockwise, 60 deg/s at most
    v.advance(5.0)
    assert abs(wrap_pi(_yaw(v) - (psi1 - math.radians(10)))) < math.radians(3)   # all the way round


def test_region_of_interest_points_the_nose_until_a_new_kind_of_target():
    v = _hover()
    assert v.set_roi((0.0, 40.0)).ok                            # 40 m north
    assert v.set_position_target(PositionTarget(pos_enu=(30.0, 0.0, 5.0))).ok
    for _ in range(20):
        v.advance(1.0)
        p = v.estimate.pos
        bearing = math.atan2(40.0 - p[1], 0.0 - p[0])
        if v.time_s > 10.0:
            assert abs(wrap_pi(_yaw(v) - bearing)) < math.radians(8), (v.time_s, _yaw(v), bearing)
    # a velocity target after position targets: ArduCopter's GUIDED sub-mode change drops the ROI
    assert v.set_position_target(PositionTarget(vel_enu=(0.0, 1.0, 0.0))).ok
    assert v.heading is None
    assert v.set_roi(None).ok


def test_roi_and_yaw_are_ignored_where_arducopter_flies_no_auto_yaw():
    v = _hover()
    assert v.set_mode(Mode.LOITER).ok
    psi = _yaw(v)
    assert v.set_roi((0.0, -50.0)).ok and v.set_yaw(*YawRequest.from_condition_yaw(0, 0, 0, 1)).ok
    assert v.heading is None
    v.advance(3.0)
    assert abs(wrap_pi(_yaw(v) - psi)) < math.radians(2)


def _mean_volts(v, seconds=3.0):
    vs = []
    for _ in range(int(seconds / 0.1)):
        v.advance(0.1)
        vs.append(np.mean(v.truth.motor_voltages))
    return float(np.mean(vs))


def test_gripper_release_lets_the_canister_go():
    """The load is gone: no tension, the canister on the ground below, the thrust trim lower by its weight."""
    v = _hover(alt=6.0)
    assert v.truth.tension > 0.5
    before = _mean_volts(v)
    assert v.gripper(0).ok
    v.advance(0.3)
    assert v.truth.tension > 0.5                               # the hook is still opening (0.5 s)
    v.advance(4.0)
    tr = v.truth
    assert tr.tension == 0.0 and not tr.taut
    assert tr.load_pos[2] < 0.2                                # on the ground, 6 m below the quad
    assert abs(v.estimate.pos[2] - 6.0) < 0.5                  # the quad holds its altitude
    after = _mean_volts(v)
    assert after < before - 0.05, (before, after)
    texts = _texts(v)
    assert "Gripper load releasing" in texts and "Gripper load released" in texts
    assert v.gripper(1).ok and v.gripper(2).reason.startswith("Gripper: action 2")
    v.advance(1.0)
    assert v.truth.tension == 0.0                              # grabbing again picks nothing up
    v.params.set("GRIP_ENABLE", 0)
    r = v.gripper(0)
    assert not r.ok and "GRIP_ENABLE" in r.reason


def test_guided_attitude_target_takes_off_rolls_and_levels_after_the_timeout():
    v = build_vehicle(controller="pid", seed=2)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    north = math.pi / 2
    assert v.set_attitude_target(AttitudeTarget(0.0, 0.0, north, 0.5)).ok    # 0.5: hold: stays on the ground
    v.advance(1.0)
    assert v.landed
    z0 = v.estimate.pos[2]
    for _ in range(20):                                          # 70 %: climb at (0.7-0.5)*2*1.5 = 0.6 m/s
        v.set_attitude_target(AttitudeTarget(0.0, 0.0, north, 0.7))
        v.advance(0.2)
    assert not v.landed and v.estimate.pos[2] - z0 > 1.2
    vz = v.estimate.vel[2]
    assert 0.3 < vz < 0.9
    e0, ve0 = v.estimate.pos[0], v.estimate.vel[0]
    for _ in range(10):                                          # roll 20 deg right, facing north: east
        v.set_attitude_target(AttitudeTarget(math.radians(20), 0.0, north, 0.5))
        v.advance(0.2)
    assert abs(v.estimate.euler[0] - math.radians(20)) < math.radians(4)
    assert v.estimate.vel[0] > ve0 + 3.0 and v.estimate.pos[0] > e0 + 1.0
    # no new target: after GUID_TIMEOUT (3 s) level, altitude held
    v.advance(3.5)
    v.advance(3.0)
    assert abs(v.estimate.euler[0]) < math.radians(3) and abs(v.estimate.vel[2]) < 0.2
    # a position target after it starts from where the vehicle is
    here = tuple(float(x) for x in v.estimate.pos)
    assert v.set_position_target(PositionTarget(pos_enu=here)).ok
    v.advance(15.0)
    assert math.dist(v.estimate.pos, here) < 3.0
    # outside GUIDED: refused with the reason
    v.set_mode(Mode.LOITER)
    r = v.set_attitude_target(AttitudeTarget(0.0, 0.0, north, 0.5))
    assert not r.ok and "needs GUIDED" in r.reason


def _item(seq, cmd, frame=Frame.GLOBAL_RELATIVE_ALT, **kw):
    return MissionItem(seq, int(cmd), frame, **kw)


def test_do_land_start_flies_the_landing_sequence_in_auto_rtl():
    """MAVProxy's `land`: the mission jumps to its DO_LAND_START and lands where the sequence says."""
    v = build_vehicle(controller="pid", seed=3)
    v.advance(1.0)
    o = v.origin
    far = o.to_geodetic(0.0, 60.0, 0.0)
    land = o.to_geodetic(15.0, 5.0, 0.0)
    items = [_item(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=o.lat0, y=o.lon0, z=o.alt0),
             _item(1, Cmd.NAV_TAKEOFF, z=6), _item(2, Cmd.NAV_WAYPOINT, x=far[0], y=far[1], z=6),
             _item(3, Cmd.NAV_LOITER_UNLIM, x=far[0], y=far[1], z=6),
             _item(4, Cmd.DO_LAND_START, M), _item(5, Cmd.NAV_WAYPOINT, x=land[0], y=land[1], z=6),
             _item(6, Cmd.NAV_LAND, x=land[0], y=land[1], z=0)]
    assert v.land_start().reason == "Mode change to AUTO RTL failed: No landing sequence found"
    assert v.set_mission(items).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.set_mode(Mode.AUTO).ok
    for _ in range(120):
        v.advance(1.0)
        if v.executor.current_seq == 3 and v.flight.phase == "fly" and abs(v.estimate.pos[1] - 60) < 2:
            break
    assert v.executor.current_seq == 3
    _texts(v)
    assert v.land_start().ok and v.mode == Mode.AUTO_RTL
    assert "Landing sequence start" in _texts(v)
    for _ in range(200):
        v.advance(1.0)
        if not v.armed:
            break
    assert not v.armed and v.landed
    assert math.hypot(v.estimate.pos[0] - 15.0, v.estimate.pos[1] - 5.0) < 1.5


def test_the_missions_do_items_act_on_the_vehicle():
    v = build_vehicle(controller="pid", seed=4)
    v.advance(1.0)
    o = v.origin
    wp = o.to_geodetic(10.0, 0.0, 0.0)
    items = [_item(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=o.lat0, y=o.lon0, z=o.alt0),
             _item(1, Cmd.NAV_TAKEOFF, z=5), _item(2, Cmd.DO_SET_SERVO, M, param1=9, param2=1850),
             _item(3, Cmd.DO_SET_RELAY, M, param1=2, param2=1),
             _item(4, Cmd.CONDITION_YAW, M, param1=270, param2=45, param3=0, param4=0),    # west
             _item(5, Cmd.NAV_WAYPOINT, x=wp[0], y=wp[1], z=5, param1=3),
             _item(6, Cmd.DO_GRIPPER, M, param1=1, param2=0), _item(7, Cmd.NAV_LOITER_TIME, x=wp[0], y=wp[1], z=5,
                                                                    param1=3),
             _item(8, Cmd.NAV_LAND, x=wp[0], y=wp[1], z=0)]
    assert v.set_mission(items).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.set_mode(Mode.AUTO).ok
    for _ in range(120):
        v.advance(1.0)
        if not v.armed:
            break
    assert not v.armed
    tel = v.telemetry()
    assert tel.servo_outputs[8] == 1850 and v.outputs.relay[2]
    assert abs(wrap_pi(_yaw(v) - math.pi)) < math.radians(5)     # it faced west
    assert v.loop.plant.load_released and v.truth.tension == 0.0
