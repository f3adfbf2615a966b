import pytest

from autopilot.flight import Phase
from autopilot.modes.auto import AUTO_NO_TAKEOFF, Auto, can_start
from mission.executor import MissionState
from mission.nav import NavCommand, NavKind
from mode_fake import FakeExecutor, FakeVehicle


def test_auto_needs_a_mission():
    r = Auto().enter(FakeVehicle(mission_count=1))
    assert not r.ok and r.reason == "Mode change to AUTO failed: no mission loaded"
    assert not Auto.allows_arming


def test_on_the_ground_the_mission_must_begin_with_a_takeoff():
    ex = FakeExecutor(takeoff_first=False)
    v = FakeVehicle(landed=True, phase=Phase.IDLE, executor=ex, mission_count=3)
    r = Auto().enter(v)
    assert not r.ok and r.reason == AUTO_NO_TAKEOFF
    assert can_start(FakeVehicle(executor=ex, mission_count=3))            # flying: any mission
    assert can_start(FakeVehicle(armed=False, landed=True, executor=ex, mission_count=3))
    assert Auto().enter(FakeVehicle(landed=True, phase=Phase.IDLE, executor=FakeExecutor(), mission_count=3)).ok


def test_entering_resumes_a_paused_mission_else_starts_it_and_leaving_pauses_it():
    ex = FakeExecutor(state=MissionState.PAUSED)
    v = FakeVehicle(executor=ex, mission_count=3)
    Auto().start(v, None)
    assert ex.calls == [("resume",)]
    Auto().exit(v, None)
    assert ex.calls[-1] == ("pause",) and ex.state == MissionState.PAUSED
    ex = FakeExecutor()
    Auto().start(FakeVehicle(executor=ex, mission_count=3), None)
    assert ex.calls == [("start", None)]


def test_an_active_mission_is_never_watched():
    ex = FakeExecutor()
    v = FakeVehicle(executor=ex, mission_count=3)
    assert Auto().watchable(v)
    ex.state = MissionState.ACTIVE
    assert not Auto().watchable(v)


@pytest.mark.parametrize("cmd,calls,phase", [
    (NavCommand(NavKind.POSITION, pos_enu=(5.0, 6.0, 7.0), yaw=0.3), [], Phase.FLY),
    (NavCommand(NavKind.LAND, pos_enu=(5.0, 6.0, 7.0)), [("begin_land", (5.0, 6.0))], Phase.LAND),
    (NavCommand(NavKind.RETURN), [("begin_rtl",)], Phase.RTL_CLIMB),
    (NavCommand(NavKind.RTL, reason="snag"), [("change_mode", "RTL")], Phase.HOLD),
    (NavCommand(NavKind.IDLE), [], Phase.HOLD),
])
def test_the_step_flies_what_the_executor_asks(cmd, calls, phase):
    ex = FakeExecutor(state=MissionState.ACTIVE, commands=[cmd])
    v = FakeVehicle(executor=ex, mission_count=3)
    Auto().step(v)
    assert ex.calls == [("tick", 10.0)]
    assert v.calls == calls and v.flight.phase == phase
    if cmd.kind == NavKind.POSITION:
        assert v.shaper.goal == (5.0, 6.0, 7.0) and v.flight.yaw == 0.3
    if cmd.kind == NavKind.RTL:
        assert v.texts == ["Mission: RTL (snag)"]


def test_on_the_ground_a_takeoff_command_lifts_off_and_disarm_ends_the_mission():
    ex = FakeExecutor(state=MissionState.ACTIVE, commands=[NavCommand(NavKind.TAKEOFF, pos_enu=(0.0, 0.0, 6.0),
                                                                      speed_xy=2.0)])
    v = FakeVehicle(landed=True, phase=Phase.IDLE, executor=ex, mission_count=3)
    Auto().step(v)
    assert v.calls == [("begin_takeoff", 6.0)] and v.shaper.goal == (0.0, 0.0, 6.0) and v.speed_override == 2.0
    ex.commands = [NavCommand(NavKind.DISARM)]
    Auto().step(v)
    assert v.calls[-1] == ("disarm_now", "mission complete")


def test_a_paused_mission_is_not_stepped():
    ex = FakeExecutor(state=MissionState.PAUSED, commands=[NavCommand(NavKind.RETURN)])
    v = FakeVehicle(executor=ex, mission_count=3)
    Auto().step(v)
    assert ex.calls == [] and v.calls == []
