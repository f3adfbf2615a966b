"""The vehicle's reaction to what the plant says happened (autopilot.crash): a LAND over the pond ends
in a ditching (no ground to detect, as ArduCopter's would), which stops the motors, reports
MAV_STATE_EMERGENCY, says so at CRITICAL, marks the flight report and refuses to arm again; a fast
touchdown is a hard landing in the messages and the report."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import PositionTarget, SystemStatus
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from gcs_bridge import telemetry as T
from mission.status import Severity


def _fly(v, dx: float, alt: float = 4.0):
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(alt).ok
    v.advance(8.0)
    h = v.home
    assert v.set_position_target(PositionTarget(pos_enu=(h[0] + dx, h[1], h[2] + alt))).ok
    v.advance(25.0)


def _until_disarmed(v, limit_s: float = 60.0):
    for _ in range(int(limit_s)):
        v.advance(1.0)
        if not v.armed:
            return


def test_land_over_water_ditches_stops_the_motors_and_reports_emergency():
    v = build_vehicle(controller="pid")
    _fly(v, -40.0)                                   # 40 m west of home: over the Round Pond
    assert v._over_water(v.loop.estimate.pos)
    assert v.land().ok
    _until_disarmed(v)
    assert not v.armed and v.crash.crashed == "ditched"
    tel = v.telemetry()
    assert tel.system_status == SystemStatus.EMERGENCY
    assert T.SYSTEM_STATUS[tel.system_status] == mav.MAV_STATE_EMERGENCY
    # disarmed on the pond's bottom: ON_GROUND, as ArduCopter's land detector says of any disarmed vehicle
    from autopilot.interface import LandedState
    assert not v.loop.state.landed and tel.landed_state == LandedState.ON_GROUND
    assert T.LANDED_STATE[tel.landed_state] == mav.MAV_LANDED_STATE_ON_GROUND
    msgs = v.flights[-1]["messages"]
    assert any(m["severity"] == Severity.CRITICAL and m["text"].startswith("Crash: ditched") for m in msgs)
    assert v.flights[-1]["crash"] == "ditched"
    assert v.truth.frame_in_water
    r = v.arm()
    assert not r.ok and "crashed (ditched)" in r.reason


def test_fs_crash_check_zero_leaves_the_motors_running():
    """FS_CRASH_CHECK 0 (ArduCopter's crash check off): the ditching is still announced, recorded and
    refuses the next arming, but the motors are not stopped."""
    v = build_vehicle(controller="pid")
    v.params.set("FS_CRASH_CHECK", 0, persist=False)
    _fly(v, -40.0)
    v.drain_events()
    assert v.land().ok
    for _ in range(60):
        v.advance(1.0)
        if v.crash.crashed:
            break
    v.advance(1.0)
    assert v.crash.crashed == "ditched" and v.armed
    texts = [e.text for e in v.drain_events() if e.kind == "statustext"]
    assert any(t.startswith("Crash: ditched") and t.endswith("motors not stopped (FS_CRASH_CHECK 0)") for t in texts)
    assert not any(t.startswith("Disarming motors") for t in texts)


def test_land_on_the_shore_is_no_crash():
    v = build_vehicle(controller="pid")
    _fly(v, 8.0)                                     # east of home: grass
    assert v.land().ok
    _until_disarmed(v)
    assert not v.armed and v.crash.crashed == "" and v.telemetry().system_status == SystemStatus.STANDBY
    s = v.flights[-1]
    assert s["crash"] is None and s["hard_landings"] == 0 and len(s["touchdowns"]) >= 1
    assert s["touchdowns"][0]["speed_mps"] < 1.0
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok


def test_a_fast_touchdown_is_a_hard_landing():
    v = build_vehicle(controller="pid")
    v.params.set("LAND_SPEED", 200, persist=False)       # 2 m/s: above contact.hard_landing_speed
    v.params.set("LAND_SPEED_HIGH", 200, persist=False)
    v.params.set("WPNAV_SPEED_DN", 500, persist=False)
    _fly(v, 8.0)
    assert v.land().ok
    _until_disarmed(v)
    s = v.flights[-1]
    assert s["hard_landings"] >= 1, s["touchdowns"]
    assert any(m["severity"] == Severity.WARNING and m["text"].startswith("Hard landing") for m in s["messages"])
    assert v.crash.crashed == ""


def test_the_sampling_mission_keeps_its_snatches_in_the_report_not_in_statustexts():
    """The built-in sampling mission (default config): the lift-off jerks the empty canister to 10-12x its
    dry weight (about 12 N) and the elastic cord records some 25 slack -> taut events; none comes near
    twice the weight of quad and load, so no STATUSTEXT says "Cable snatch" (issue 31: 11-14 of them, half
    of all texts, each divided by the buoyancy-reduced weight) while the report keeps every one."""
    from mission.builtin import builtin_mission_items
    v = build_vehicle(controller="adrc")
    v.advance(1.5)
    assert v.set_mission(builtin_mission_items()).ok
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.mission_start().ok
    _until_disarmed(v, 300.0)
    s = v.flights[-1]
    assert not any("snatch" in m["text"].lower() for m in s["messages"]), [m["text"] for m in s["messages"]]
    sn = s["snatches"]
    assert len(sn) >= 10 and not any(x["above_limit"] for x in sn)
    assert max(x["x_dry_weight"] for x in sn) > 8.0 and s["max_snatch_tension_n"] == max(x["peak_n"] for x in sn)
    from slung_sitl.report import markdown
    assert "## Cable snatches" in markdown(s) and f"{len(sn)} slack -> taut events, 0 above" in markdown(s)


def test_land_speed_is_not_capped_by_wpnav_speed_dn():
    """As ArduCopter (Mode::land_run_vertical_control): LAND_SPEED 2 m/s with the default WPNAV_SPEED_DN
    (0.8 m/s) descends at 2 m/s ("don't speed up for landing": not slower up high either; the PID follows
    at 1.7 m/s) and touches down hard (it touched down at 0.65 m/s when the descent was min(LAND_SPEED, WPNAV_SPEED_DN)); a
    LAND_SPEED below WPNAV_SPEED_DN is kept below LAND_ALT_LOW."""
    v = build_vehicle(controller="pid")
    v.params.set("LAND_SPEED", 200, persist=False)
    assert v.params["WPNAV_SPEED_DN"] == 80
    _fly(v, 8.0)
    assert v.land().ok
    rows = []
    while v.armed and len(rows) < 3000:
        v.advance(0.02)
        rows.append((v.time_s, -float(v.loop.state.vel[2])))
    s = v.flights[-1]
    t_td = s["touchdowns"][0]["t"]
    last = [vz for t, vz in rows if t_td - 0.8 <= t < t_td - 0.1]      # the final descent, on its way down
    assert 1.5 < sum(last) / len(last) < 2.2          # (the PID's climb-rate tracking lags: 1.7)
    assert s["touchdowns"][0]["speed_mps"] > 1.5 and s["hard_landings"] >= 1
    # and a slow LAND_SPEED under a fast WPNAV_SPEED_DN: LAND_SPEED near the ground
    v = build_vehicle(controller="pid")
    v.params.set("LAND_SPEED", 30, persist=False)
    v.params.set("WPNAV_SPEED_DN", 300, persist=False)
    _fly(v, 8.0)
    assert v.land().ok
    _until_disarmed(v)
    assert v.flights[-1]["touchdowns"][0]["speed_mps"] == pytest.approx(0.3, abs=0.1)
