"""The vehicle's mode switch (Vehicle.change_mode) as ArduCopter's Copter::set_mode: the same mode again
changes nothing, a refusal changes nothing, else the old mode exits and the new one starts."""
from __future__ import annotations

import pytest

from autopilot.flight import Phase
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items
from mission.executor import MissionState
from mission.status import EventKind


@pytest.fixture
def hovering():
    v = build_vehicle(controller="pid")
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(5.0).ok
    for _ in range(100):
        v.advance(0.1)
        if v.flight.phase == Phase.HOLD:
            break
    assert v.flight.phase == Phase.HOLD
    v.drain_events()
    return v


def mode_events(v):
    return [e.data["mode"] for e in v.drain_events() if e.kind == EventKind.MODE]


def test_the_same_mode_again_changes_nothing(hovering):
    v = hovering
    flight = v.flight
    assert v.set_mode(Mode.GUIDED).ok
    assert v.flight is flight and mode_events(v) == []


def test_a_refusal_changes_nothing(hovering):
    v = hovering
    flight = v.flight
    r = v.set_mode(Mode.AUTO)
    assert not r.ok and r.reason == "Mode change to AUTO failed: no mission loaded"
    r = v.set_mode(Mode.POSHOLD)
    assert not r.ok and "POSHOLD (16)" in r.reason
    assert v.mode == Mode.GUIDED and v.flight is flight and mode_events(v) == []
    assert not v.set_mode("NO_SUCH_MODE").ok


def test_leaving_auto_pauses_the_mission_and_entering_it_again_resumes_it(hovering):
    v = hovering
    assert v.set_mission(builtin_mission_items()).ok
    assert v.set_mode(Mode.AUTO).ok and v.executor.state == MissionState.ACTIVE
    v.advance(2.0)
    seq = v.executor.current_seq
    assert v.set_mode(Mode.LOITER).ok and v.executor.state == MissionState.PAUSED
    assert v.flight.phase == Phase.HOLD
    assert v.set_mode(Mode.AUTO).ok and v.executor.state == MissionState.ACTIVE and v.executor.current_seq == seq
    assert mode_events(v) == ["AUTO", "LOITER", "AUTO"]


def test_disarmed_a_mode_is_selected_but_not_flown():
    v = build_vehicle(controller="pid")
    v.advance(1.0)
    assert v.set_mode(Mode.RTL).ok and v.mode == Mode.RTL and v.flight.phase == Phase.IDLE
    assert not v.arm().ok                                  # RTL does not allow arming
    assert v.set_mode(Mode.LOITER).ok and v.arm().ok


def test_rtl_after_alt_hold_starts_where_the_vehicle_drifted(hovering):
    v = hovering
    assert v.set_mode(Mode.ALT_HOLD).ok
    v.shaper.pos[0] += 3.0            # (as if the vehicle had drifted 3 m from the held target)
    est = v.estimate.pos
    assert v.set_mode(Mode.RTL).ok and v.flight.phase == Phase.RTL_CLIMB
    assert abs(v.shaper.goal[0] - est[0]) < 1e-9 and abs(v.shaper.goal[1] - est[1]) < 1e-9


@pytest.mark.parametrize("rtl_alt_cm, climb_to", [(1000, 10.0), (0, 5.0), (300, 5.0)])
def test_rtl_climbs_to_rtl_alt_or_returns_at_the_current_altitude(hovering, rtl_alt_cm, climb_to):
    """RTL_ALT 0 is QGroundControl's "Return at current altitude" (ArduCopter takes it): accepted, and an RTL
    from a 5 m hover returns at 5 m; a lower RTL_ALT does not descend first; 10 m climbs to 10 m."""
    v = hovering
    v.params.set("RTL_ALT", rtl_alt_cm)
    assert v.params["RTL_ALT"] == rtl_alt_cm
    assert v.set_mode(Mode.RTL).ok and v.flight.phase == Phase.RTL_CLIMB
    assert abs(v.shaper.goal[2] - v.home[2] - climb_to) < 0.1, v.shaper.goal
