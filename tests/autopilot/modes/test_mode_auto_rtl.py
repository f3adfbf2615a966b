"""AUTO_RTL (27): ArduCopter's "AUTO in disguise" entered by DO_LAND_START / DO_SET_MODE 27: the mission
flown from its nearest DO_LAND_START; refused without one."""
from autopilot.flight import Phase
from autopilot.modes.auto_rtl import NO_SEQUENCE, AutoRtl
from mission.executor import MissionState
from mission.nav import DoAction, NavCommand, NavKind
from mode_fake import FakeExecutor, FakeVehicle


def test_without_a_landing_sequence_it_is_refused_with_ardupilots_reason():
    v = FakeVehicle(executor=FakeExecutor(), mission_count=3)
    r = AutoRtl().enter(v)
    assert not r.ok and r.reason == NO_SEQUENCE == "Mode change to AUTO RTL failed: No landing sequence found"
    assert v.texts == ["Unable to start landing sequence"]
    assert not AutoRtl().enter(FakeVehicle(mission_count=1)).ok       # no mission at all
    assert AutoRtl.number == 27 and not AutoRtl.allows_arming and AutoRtl.auto_yaw


def test_it_starts_the_mission_at_the_nearest_landing_start():
    ex = FakeExecutor(state=MissionState.PAUSED)
    ex.land_start_seq = 4
    v = FakeVehicle(executor=ex, mission_count=6)
    assert AutoRtl().enter(v).ok
    AutoRtl().start(v, None)
    assert ("landing_start", (3.0, 4.0, 4.8)) in ex.calls          # asked from where the vehicle is
    assert ex.calls[-1] == ("start", 4)                            # not resumed where it was: jumped
    assert "Landing sequence start" in v.texts


def test_on_the_ground_the_sequence_must_take_off():
    ex = FakeExecutor(takeoff_first=False)
    ex.land_start_seq = 2
    v = FakeVehicle(landed=True, phase=Phase.IDLE, executor=ex, mission_count=4)
    assert not AutoRtl().enter(v).ok


def test_it_flies_the_mission_and_its_do_actions_as_auto():
    ex = FakeExecutor(state=MissionState.ACTIVE, commands=[NavCommand(NavKind.LAND, pos_enu=(1.0, 2.0, 3.0))])
    ex.actions = [DoAction("gripper", 0, 5)]
    v = FakeVehicle(executor=ex, mission_count=6)
    AutoRtl().step(v)
    assert v.calls == [("begin_land", (1.0, 2.0)), ("do_action", "gripper", 0)]
