from autopilot.flight import Phase
from autopilot.modes.guided import Guided
from mode_fake import FakeVehicle


def test_guided_is_armable_takes_targets_and_the_gcs_takeoff():
    g = Guided()
    assert g.allows_arming and g.accepts_guided_targets and g.user_takeoff and g.requires_position
    assert g.enter(FakeVehicle()).ok


def test_entered_in_flight_it_holds_on_the_ground_it_waits():
    v = FakeVehicle()
    Guided().start(v, None)
    assert v.calls == [("hold_here",)]
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    Guided().start(v, None)
    assert v.calls == []


def test_without_a_position_it_is_refused():
    r = Guided().enter(FakeVehicle(position_ok=False))
    assert not r.ok and r.reason == "Mode change to GUIDED failed: requires position"
