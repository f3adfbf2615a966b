"""Upload-time validation: anything the vehicle would not execute is refused, naming item and reason."""
from __future__ import annotations

import math

from autopilot.params import ParamStore, all_params
from mission.items import Cmd, Frame, MissionItem
from mission.params import MISSION_PARAMS
from mission.validate import check_mission, mission_errors, validate_items
from mission_helpers import mk, sampling_mission


def test_params_section_is_in_the_table_and_sane():
    names = {d.name for d in all_params()}
    for d in MISSION_PARAMS:
        assert d.name in names and len(d.name) <= 16 and d.units is not None and d.description
    for n in ("SAMPLE_VOLUME", "SAMPLE_DEPTH", "SAMPLE_TIME_MAX", "SAMPLE_RADIUS", "SAMPLE_SWING_MAX",
              "SAMPLE_SETTLE_S", "SAMPLE_TENS_MAX", "SAMPLE_LIFT_MARG", "SAMPLE_DIP_SPEED", "SAMPLE_FS_GCS"):
        assert n in names


def test_good_mission_accepted():
    assert validate_items(sampling_mission()) == []
    assert check_mission(sampling_mission(), ParamStore()).ok


def test_unsupported_command_refused_with_name():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5)))
    items.append(MissionItem(2, 205, Frame.MISSION, param1=9, param2=1500))
    errs = mission_errors(items)
    assert len(errs) == 1 and errs[0].seq == 2 and errs[0].mav_result == "MAV_MISSION_UNSUPPORTED"
    assert "item 2 (DO_MOUNT_CONTROL)" in str(errs[0]) and "not supported" in str(errs[0])
    r = check_mission(items)
    assert not r.ok and r.code == "unsupported" and "DO_MOUNT_CONTROL" in r.reason


def test_unknown_number_and_frame():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5)), (Cmd.NAV_WAYPOINT, dict(east=5.0, z=5.0, frame=Frame.GLOBAL_TERRAIN_ALT)))
    items.append(MissionItem(3, 4242, Frame.MISSION))
    errs = mission_errors(items)
    assert [e.mav_result for e in errs] == ["MAV_MISSION_UNSUPPORTED_FRAME", "MAV_MISSION_UNSUPPORTED"]
    assert "MAV_CMD 4242" in str(errs[1])


def test_bad_params_named():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=0.0)),
               (Cmd.NAV_WAYPOINT, dict(east=5.0, z=5.0, param1=-1.0)),
               (Cmd.NAV_DELAY, dict(param1=-1.0)),
               (Cmd.DO_CHANGE_SPEED, dict(param1=7, param2=3)),
               (Cmd.DO_JUMP, dict(param1=40, param2=1)),
               (Cmd.NAV_WAYPOINT, dict(east=-45.0, z=0.5)),
               (Cmd.SAMPLE, dict(frame=Frame.MISSION, param1=5000.0, param2=0.1)),
               (Cmd.NAV_WAYPOINT, dict(x=math.nan, y=0.0, z=5.0)))
    errs = mission_errors(items)
    got = {(e.seq, e.field) for e in errs}
    # the SAMPLE's transit altitude is its waypoint's z: refused there (MAV_MISSION_INVALID_PARAM7)
    assert {(1, "z"), (2, "param1"), (3, "param1"), (4, "param1"), (5, "param1"), (6, "z"), (7, "param1"),
            (8, "x")} <= got
    assert [e.mav_result for e in errs if e.seq == 6] == ["MAV_MISSION_INVALID_PARAM7"]
    assert "the SAMPLE at item 7" in next(str(e) for e in errs if e.seq == 6)
    assert any("UTC" in str(e) for e in errs if e.seq == 3)


def test_jump_loop_without_navigation_refused():
    items = mk((Cmd.NAV_TAKEOFF, dict(z=5)), (Cmd.DO_CHANGE_SPEED, dict(param1=1, param2=2)),
               (Cmd.DO_JUMP, dict(param1=2, param2=-1)))
    errs = validate_items(items)
    assert errs and "no navigation item" in errs[0]
    assert validate_items(mk((Cmd.NAV_TAKEOFF, dict(z=5)), (Cmd.DO_JUMP, dict(param1=2, param2=1))))


def test_lift_limit_at_upload():
    errs = validate_items(sampling_mission(volume=400.0), liftable_ml=300.0, battery_voltage=11.4)
    assert errs == ["item 4 (SAMPLE) param1: volume 400 mL exceeds the 300 mL the vehicle can lift at 11.4 V"]


def test_fence_checks_when_enabled():
    p = {"FENCE_ENABLE": 1, "FENCE_ALT_MAX": 6.0, "FENCE_RADIUS": 30.0}
    errs = validate_items(sampling_mission(), p)
    assert any("FENCE_ALT_MAX" in e for e in errs) and any("FENCE_RADIUS" in e for e in errs)
    assert validate_items(sampling_mission(), {"FENCE_ENABLE": 0, "FENCE_RADIUS": 30.0}) == []


def test_sequence_checked():
    items = sampling_mission()
    items[2] = items[2].with_seq(7)
    assert mission_errors(items)[0].mav_result == "MAV_MISSION_INVALID_SEQUENCE"


def test_sample_has_no_position_of_its_own():
    """x/y of a SAMPLE must be 0 (a client would scale them differently); a SAMPLE that keeps its point
    there (the old encoding) is refused with MAV_MISSION_INVALID_PARAM5_X and how to convert the file."""
    items = sampling_mission()
    old = [i if i.command != Cmd.SAMPLE else MissionItem(i.seq, Cmd.SAMPLE, Frame.GLOBAL_RELATIVE_ALT,
                                                         250, 0, 0, 0, 515055500.0, -1825298.0, 8.0)
           for i in items]
    e = mission_errors(old)[0]
    assert (e.seq, e.field, e.mav_result) == (4, "x", "MAV_MISSION_INVALID_PARAM5_X")
    assert "5.15056e+08" in str(e) and "slung-sitl plan OLD -o NEW" in str(e)
    r = check_mission(old)
    assert not r.ok and r.code == "invalid_param5_x" and r.reason.startswith("item 4 (SAMPLE) x:")


def test_sample_needs_a_waypoint_with_a_position_before_it():
    no_anchor = mk((Cmd.NAV_TAKEOFF, dict(z=8.0)), (Cmd.SAMPLE, dict(frame=Frame.MISSION)))
    e = mission_errors(no_anchor)[0]
    assert (e.seq, e.field, e.mav_result) == (2, "mission", "MAV_MISSION_INVALID")
    assert "no NAV_WAYPOINT with a position before it" in str(e)
    # DO items and further SAMPLEs may stand between the waypoint and the SAMPLE
    two = mk((Cmd.NAV_TAKEOFF, dict(z=8.0)), (Cmd.NAV_WAYPOINT, dict(east=-45.0, z=8.0)),
             (Cmd.DO_CHANGE_SPEED, dict(param1=1, param2=2)), (Cmd.SAMPLE, dict(frame=Frame.MISSION)),
             (Cmd.SAMPLE, dict(frame=Frame.MISSION)))
    assert mission_errors(two) == []
    assert mission_errors(mk((Cmd.NAV_TAKEOFF, dict(z=8.0)), (Cmd.NAV_WAYPOINT, dict(east=-45.0, z=8.0)),
                             (Cmd.SAMPLE, dict(frame=Frame.LOCAL_NED))))[0].mav_result == "MAV_MISSION_UNSUPPORTED_FRAME"


def test_altitudes_as_arducopter_bounds_them():
    """An absolute (GLOBAL, AMSL) item is stored whatever its height against home, as ArduPilot stores
    it (dronekit's mission_import_export file: 100 m AMSL with home at 584 m); a relative one below home
    stays refused; the vehicle's home is the reference, not the uploaded item 0 (a placeholder there, as
    dronekit's mission_basic sends, or a PX4 plan's null altitude, is no error)."""
    from mission_helpers import HOME_ALT, HOME_LAT, HOME_LON, ll
    lat, lon = ll(20.0, 10.0)
    low = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=HOME_LAT, y=HOME_LON, z=HOME_ALT),
           MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL, x=lat, y=lon, z=HOME_ALT - 484.0),
           MissionItem(2, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=lat, y=lon, z=HOME_ALT - 484.0)]
    assert mission_errors(low) == []
    assert mission_errors(low, home=(HOME_LAT, HOME_LON, HOME_ALT)) == []
    rel = low[:1] + [MissionItem(1, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=lat, y=lon, z=-5.0)]
    assert [e.field for e in mission_errors(rel)] == ["z"] and "below home" in str(mission_errors(rel)[0])
    high = low[:1] + [MissionItem(1, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=lat, y=lon, z=HOME_ALT + 900.0)]
    assert "exceeds the altitude limit" in str(mission_errors(high)[0])          # the ceiling still holds
    placeholder = [MissionItem(0, Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, z=10.0)] + high[1:]
    assert mission_errors(placeholder, home=(HOME_LAT, HOME_LON, HOME_ALT))      # checked against the real home
    null_home = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=HOME_LAT, y=HOME_LON, z=math.nan)] + low[1:]
    assert mission_errors(null_home) == []
