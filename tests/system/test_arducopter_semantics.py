"""ArduCopter's rules the clients rely on, over the real vehicle in simulation time: AUTO on the ground
needs a take-off first, NAV_TAKEOFF flies param7 (PILOT_TKOFF_ALT is the pilot's), parameters read at
start say so when set."""
from __future__ import annotations

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge.core import MavlinkCore
from mission.builtin import builtin_mission_items
from mission.items import Cmd, Frame, MissionItem
from pymavlink.dialects.v20 import ardupilotmega as mav


def _armed_on_ground(items):
    v = build_vehicle(controller="adrc")
    v.advance(1.0)
    assert v.set_mission(items).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    return v


def _no_takeoff_mission():
    home = builtin_mission_items()[0]
    return [home, MissionItem(1, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=home.x + 1e-4, y=home.y, z=5.0)]


def test_auto_refused_on_the_ground_without_a_takeoff_first():
    v = _armed_on_ground(_no_takeoff_mission())
    r = v.set_mode(Mode.AUTO)
    assert not r.ok and r.reason == "Auto: Missing Takeoff Cmd" and r.code == "failed"
    r = v.mission_start()
    assert not r.ok and r.reason == "Auto: Missing Takeoff Cmd"
    assert v.mode == Mode.GUIDED and v.armed                 # nothing happened: still armed in GUIDED
    v.advance(2.0)
    assert v.armed


def test_auto_accepted_with_a_takeoff_first_and_in_the_air():
    v = _armed_on_ground(builtin_mission_items())
    assert v.set_mode(Mode.AUTO).ok and v.executor.state == "active"
    # in the air any mission may start (ArduCopter checks only on the ground)
    v = _armed_on_ground(_no_takeoff_mission())
    assert v.takeoff(3.0).ok
    v.advance(4.0)
    assert not v.landed and v.set_mode(Mode.AUTO).ok


def test_auto_refusal_reaches_the_gcs_as_failed_with_the_reason():
    v = _armed_on_ground(_no_takeoff_mission())
    core = MavlinkCore(v, sysid=1)
    gcs = mav.MAVLink(None, 255, 190)
    buf = []
    gcs.file = type("F", (), {"write": lambda self, b: buf.append(bytes(b))})()
    gcs.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3, 0, 0, 0, 0, 0)
    core.receive(b"".join(buf), "gcs", 1000.0, v.time_s)
    parser = mav.MAVLink(None)
    got = [m for _, f in core.poll(1000.01, v.time_s) for m in parser.parse_buffer(f) or []]
    ack = [m for m in got if m.get_type() == "COMMAND_ACK"][0]
    assert ack.result == mav.MAV_RESULT_FAILED
    assert "Auto: Missing Takeoff Cmd" in [m.text for m in got if m.get_type() == "STATUSTEXT"]


def test_takeoff_flies_param7_not_pilot_tkoff_alt():
    v = build_vehicle(controller="adrc")
    v.advance(1.0)
    assert float(v.params["PILOT_TKOFF_ALT"]) == 250.0
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok
    assert not v.takeoff(0.0).ok                               # not above the vehicle: refused as ArduCopter
    assert v.takeoff(2.0).ok
    v.advance(10.0)
    alt = v.telemetry().pos_enu[2] - v.home[2]
    assert abs(alt - 2.0) < 0.2, alt                          # 2 m, not PILOT_TKOFF_ALT's 2.5 m


def test_parameter_read_at_start_says_so_when_set():
    v = build_vehicle(controller="adrc")
    core = MavlinkCore(v, sysid=1)
    gcs = mav.MAVLink(None, 255, 190)
    buf = []
    gcs.file = type("F", (), {"write": lambda self, b: buf.append(bytes(b))})()
    parser = mav.MAVLink(None)
    for name, value in (("SENS_LATENCY", 3), ("WPNAV_SPEED", 400)):
        buf.clear()
        gcs.param_set_send(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32)
        core.receive(b"".join(buf), "gcs", 1000.0, v.time_s)
        got = [m for _, f in core.poll(1000.01, v.time_s) for m in parser.parse_buffer(f) or []]
        texts = [m.text for m in got if m.get_type() == "STATUSTEXT"]
        assert float(v.params[name]) == value
        if name == "SENS_LATENCY":
            assert any(t.startswith("SENS_LATENCY set to 3: takes effect at the next") for t in texts), texts
        else:
            assert not texts                                  # a live parameter acts at once, silently
    assert v.params.definition("SENS_LATENCY").reboot and not v.params.definition("WPNAV_SPEED").reboot


# ---------------------------------------------------------------- a mission replaced while AUTO flies
def _square(v, side=20.0, alt=8.0, shift=0.0):
    """Home, TAKEOFF, four waypoints of a square ``side`` m (moved ``shift`` m east), relative altitude."""
    o = v.origin
    lat0, lon0, alt0 = o.to_geodetic(*v.home)
    items = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=lat0, y=lon0, z=alt0),
             MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, z=alt)]
    for k, (e, n) in enumerate(((0, side), (side, side), (side, 0), (0, 0))):
        lat, lon, _ = o.to_geodetic(e + shift, n, 0.0)
        items.append(MissionItem(2 + k, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=lat, y=lon, z=alt))
    return items


def _flying_item(seq, items=None):
    """The real vehicle in AUTO, flying towards item ``seq`` of the square."""
    v = build_vehicle(controller="adrc")
    v.advance(1.0)
    items = items or _square(v)
    assert v.set_mission(items).ok and v.set_mode(Mode.GUIDED).ok and v.arm().ok
    assert v.set_mode(Mode.AUTO).ok
    for _ in range(600):
        v.advance(0.2)
        if v.executor.current_seq == seq:
            v.advance(1.0)
            return v
    raise AssertionError(f"never reached item {seq}")


def _texts(v):
    return [e.text for e in v.drain_events() if e.kind == "statustext"]


def _fly_to_end(v, limit_s=240.0):
    reached, t0 = [], v.time_s
    while v.time_s - t0 < limit_s and v.executor.state == "active":
        v.advance(0.2)
        reached += [e.seq for e in v.drain_events() if e.kind == "item_reached"]
    return reached


def test_a_mission_uploaded_in_auto_goes_on_from_the_current_index():
    """ArduCopter (ModeAuto::run, AP_Mission_ChangeDetector): the leg being flown changed in the new
    mission, so it restarts as the new mission's item at the same index, and the mission goes on with
    the new items to its end. Before: the upload made a new, unstarted mission and the vehicle hovered
    in AUTO after the leg."""
    v = _flying_item(3)
    _texts(v)
    moved = _square(v, shift=15.0)
    assert v.set_mission(moved).ok
    assert v.executor.state == "active" and v.executor.current_seq == 3
    assert "Auto mission changed, restarted command" in _texts(v)
    reached = _fly_to_end(v)
    assert reached[:3] == [3, 4, 5] and v.executor.state == "complete"
    e, n, _ = v.origin.to_enu(moved[5].x, moved[5].y, v.origin.alt0)
    pos = v.telemetry().pos_enu
    assert abs(pos[0] - e) < 2.0 and abs(pos[1] - n) < 2.0          # at the new last corner, not the old one


def test_the_same_mission_uploaded_again_changes_nothing_and_a_shorter_one_ends_after_the_leg():
    v = _flying_item(3)
    _texts(v)
    assert v.set_mission(_square(v)).ok                       # QGC and dronekit send the whole mission again
    assert v.executor.current_seq == 3 and not [t for t in _texts(v) if "mission changed" in t]
    short = _square(v)[:3]                                    # home, take-off, first corner: no item 3
    assert v.set_mission(short).ok
    assert "Auto mission changed but failed to restart command" in _texts(v)
    reached = _fly_to_end(v)
    assert reached == [3] and v.executor.state == "complete"  # the leg in progress, then the end


def _mav(v):
    core = MavlinkCore(v, sysid=1)
    gcs = mav.MAVLink(None, 255, 190)
    buf = []
    gcs.file = type("F", (), {"write": lambda self, b: buf.append(bytes(b))})()
    parser = mav.MAVLink(None)

    def send(msg):
        buf.clear()
        gcs.send(msg)
        core.receive(b"".join(buf), "gcs", 1000.0 + v.time_s, v.time_s)
        return [m for _, f in core.poll(1000.01 + v.time_s, v.time_s) for m in parser.parse_buffer(f) or []]
    return gcs, send


def test_clearing_a_running_mission_is_refused_with_the_reason():
    """AP_Mission::clear refuses while the mission runs armed: MAV_MISSION_ERROR, here with the reason;
    an upload of home alone is the same clear. Out of AUTO the clear is accepted. Before: accepted while
    the vehicle kept flying the deleted leg."""
    v = _flying_item(3)
    gcs, send = _mav(v)
    for msg in (gcs.mission_clear_all_encode(1, 1, 0), gcs.mission_count_encode(1, 1, 0, 0)):
        got = send(msg)
        ack = [m for m in got if m.get_type() == "MISSION_ACK"][0]
        assert ack.type == mav.MAV_MISSION_ERROR
        assert "Mission clear refused: the mission is running (item 3); leave AUTO first" in \
            "".join(m.text for m in got if m.get_type() == "STATUSTEXT")
        assert v.mission_count == 6 and v.executor.state == "active"
    assert v.set_mode(Mode.LOITER).ok
    got = send(gcs.mission_clear_all_encode(1, 1, 0))
    assert [m.type for m in got if m.get_type() == "MISSION_ACK"] == [mav.MAV_MISSION_ACCEPTED]
    assert v.mission_count == 0 and v.executor is None


def test_mission_set_current_0_in_auto_restarts_at_item_1():
    v = _flying_item(4)
    gcs, send = _mav(v)
    got = send(gcs.mission_set_current_encode(1, 1, 0))
    assert [m.seq for m in got if m.get_type() == "MISSION_CURRENT"][-1] == 1
    assert v.executor.current_seq == 1 and v.executor.state == "active"


def test_home_within_arducopters_limits_and_absolute_altitudes_stored_as_sent():
    """DO_SET_HOME is refused only beyond ArduCopter's 50 km of altitude from the EKF origin (dronekit's
    vehicle_state sets home 222 m AMSL: before, refused "more than 100 m from the origin"); lat = lon = 0
    means here. A GLOBAL (AMSL) item below home is stored as sent (mission_import_export's CMAC
    mission is 484 m below home)."""
    v = build_vehicle(controller="adrc")
    v.advance(1.0)
    gcs, send = _mav(v)
    lat, lon, alt0 = v.origin.to_geodetic(*v.home)
    home0 = v.home[2]
    got = send(gcs.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, lat, lon, alt0 + 190.0))
    assert [m.result for m in got if m.get_type() == "COMMAND_ACK"] == [mav.MAV_RESULT_ACCEPTED]
    assert abs(v.home[2] - (home0 + 190.0)) < 0.1                       # (param7 is a float32)
    got = send(gcs.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, lat, lon, alt0 + 60_000.0))
    ack = [m.result for m in got if m.get_type() == "COMMAND_ACK"]
    assert ack and ack[0] != mav.MAV_RESULT_ACCEPTED and abs(v.home[2] - (home0 + 190.0)) < 0.1
    assert "50000 m" in "".join(m.text for m in got if m.get_type() == "STATUSTEXT")
    got = send(gcs.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0, 0, 0))
    assert [m.result for m in got if m.get_type() == "COMMAND_ACK"] == [mav.MAV_RESULT_ACCEPTED]
    assert abs(v.home[2]) < 1.0                                          # here, on the ground
    home_amsl = v.origin.to_geodetic(*v.home)[2]
    low = [MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=lat, y=lon, z=home_amsl),
           MissionItem(1, Cmd.NAV_TAKEOFF, Frame.GLOBAL, x=lat, y=lon, z=home_amsl - 484.0),
           MissionItem(2, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=lat + 1e-4, y=lon, z=home_amsl - 484.0)]
    assert v.set_mission(low).ok and v.get_mission() == low
    rel = [MissionItem(2, Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=lat + 1e-4, y=lon, z=-484.0)]
    r = v.check_mission(low[:2] + rel)
    assert not r.ok and "below home" in r.reason                          # relative: still refused
