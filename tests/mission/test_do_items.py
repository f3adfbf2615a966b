"""The DO items ArduCopter flies in missions that act on the vehicle (CONDITION_YAW, DO_SET_ROI*,
DO_SET_SERVO, DO_SET_RELAY, DO_REPEAT_*, DO_GRIPPER) and DO_LAND_START: validated at upload with the
field and the reason, queued in mission order as the vehicle's actions, the landing start found as
ArduPilot finds it."""
from __future__ import annotations

import math

import pytest

from autopilot.params import ParamStore
from mission.executor import MissionExecutor
from mission.items import Cmd, Frame
from mission.nav import DoAction
from mission.validate import mission_errors
from mission_helpers import FRAME, ll, mk
from mission_toy import Toy

M = dict(frame=Frame.MISSION)


def _mission():
    lat, lon = ll(20.0, 30.0)
    return mk((Cmd.NAV_TAKEOFF, dict(z=5)),
              (Cmd.CONDITION_YAW, dict(param1=90, param2=30, param3=-1, param4=0, **M)),
              (Cmd.DO_SET_ROI_LOCATION, dict(x=lat, y=lon, z=0)),
              (Cmd.DO_SET_SERVO, dict(param1=9, param2=1900, **M)),
              (Cmd.DO_REPEAT_SERVO, dict(param1=10, param2=1100, param3=2, param4=1.0, **M)),
              (Cmd.DO_SET_RELAY, dict(param1=0, param2=1, **M)),
              (Cmd.DO_REPEAT_RELAY, dict(param1=1, param2=3, param3=0.5, **M)),
              (Cmd.NAV_WAYPOINT, dict(east=10.0, z=5)),
              (Cmd.DO_SET_ROI_NONE, M),
              (Cmd.DO_GRIPPER, dict(param1=1, param2=0, **M)),
              (Cmd.DO_LAND_START, dict(**M)),
              (Cmd.NAV_LAND, dict(east=10.0, z=0)))


def test_the_items_validate():
    assert mission_errors(_mission()) == []


def test_the_actions_are_queued_in_mission_order_between_the_navigation_items():
    ex = MissionExecutor(_mission(), ParamStore(), FRAME)
    ex.start()
    got = []
    Toy().run(ex, t_max=300.0, stop=lambda toy, ex, cmd: got.extend(ex.drain_actions()))
    kinds = [a.kind for a in got]
    assert kinds == ["yaw", "roi", "servo", "repeat_servo", "relay", "repeat_relay", "roi", "gripper"]
    yaw, roi = got[0].value, got[1].value
    # heading 90 (east) anticlockwise (-1) at 30 deg/s: psi 0, turn +1 in ENU
    assert (yaw.yaw, yaw.rate, yaw.turn, yaw.relative) == (pytest.approx(0.0, abs=1e-12),
                                                           pytest.approx(math.radians(30)), 1, False)
    assert roi == pytest.approx((20.0, 30.0), abs=1e-6)
    assert got[2] == DoAction("servo", (9, 1900), 4)
    assert got[3].value == (10, 1100, 2, 1.0) and got[5].value == (1, 3, 0.5)
    assert got[6].value is None and got[7] == DoAction("gripper", 0, 10)
    assert ex.state == "complete"


def test_landing_start_is_the_nearest_do_land_start():
    """Its own location, or the next navigation item's (AP_Mission::get_landing_sequence_start)."""
    a_lat, a_lon = ll(-100.0, 0.0)
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5)),
               (Cmd.NAV_WAYPOINT, dict(east=50.0, z=5)),
               (Cmd.DO_LAND_START, dict(x=a_lat, y=a_lon, z=0)),            # at -100 E
               (Cmd.NAV_LAND, dict(east=-100.0, z=0)),
               (Cmd.DO_LAND_START, M),                                       # no location: the next one's
               (Cmd.NAV_WAYPOINT, dict(east=80.0, z=5)),
               (Cmd.NAV_LAND, dict(east=80.0, z=0)))
    ex = MissionExecutor(items, ParamStore(), FRAME)
    assert ex.landing_start((-60.0, 0.0, 5.0)) == 3
    assert ex.landing_start((60.0, 0.0, 5.0)) == 5
    assert MissionExecutor(mk((Cmd.NAV_TAKEOFF, dict(z=5)), (Cmd.NAV_LAND, dict(z=0))), ParamStore(),
                           FRAME).landing_start((0.0, 0.0, 0.0)) is None


@pytest.mark.parametrize("cmd, kw, field, why", [
    (Cmd.CONDITION_YAW, dict(param1=400), "param1", "angle 400 deg outside 0..360"),
    (Cmd.CONDITION_YAW, dict(param1=10, param4=3), "param4", "must be 0 (absolute) or 1"),
    (Cmd.CONDITION_YAW, dict(param1=10, param2=float("nan")), "param2", "rate is not a number"),
    (Cmd.DO_SET_SERVO, dict(param1=2, param2=1500), "param1", "is motor 2 (already in use)"),
    (Cmd.DO_SET_SERVO, dict(param1=17, param2=1500), "param1", "not a whole number in 1..16"),
    (Cmd.DO_SET_SERVO, dict(param1=9, param2=1500.5), "param2", "PWM 1500.5 us"),
    (Cmd.DO_REPEAT_SERVO, dict(param1=9, param2=1500, param3=2, param4=0), "param4", "cycle time 0 s"),
    (Cmd.DO_SET_RELAY, dict(param1=9, param2=1), "param1", "relay 9 is not a whole number in 0..5"),
    (Cmd.DO_REPEAT_RELAY, dict(param1=0, param2=-1, param3=1), "param2", "repeat count -1"),
    (Cmd.DO_GRIPPER, dict(param2=2), "param2", "must be 0 (release) or 1 (grab)"),
])
def test_a_bad_do_item_is_refused_naming_field_and_reason(cmd, kw, field, why):
    errs = mission_errors(mk((Cmd.NAV_TAKEOFF, dict(z=5)), (cmd, dict(kw, **M))))
    assert len(errs) == 1 and errs[0].seq == 2 and errs[0].field == field
    assert why in errs[0].reason, errs[0].reason


def test_a_bad_roi_position_is_refused():
    errs = mission_errors(mk((Cmd.NAV_TAKEOFF, dict(z=5)), (Cmd.DO_SET_ROI_LOCATION, dict(x=95.0, y=8.0))))
    assert [(e.field, "latitude/longitude" in e.reason) for e in errs] == [("x", True)]
    assert mission_errors(mk((Cmd.NAV_TAKEOFF, dict(z=5)), (Cmd.DO_SET_ROI_LOCATION, dict(x=0.0, y=0.0)))) == []
