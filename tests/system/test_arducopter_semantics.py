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
