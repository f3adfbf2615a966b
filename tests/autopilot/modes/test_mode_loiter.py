from autopilot.flight import Phase
from autopilot.modes.loiter import Loiter
from mode_fake import FakeVehicle


def test_loiter_holds_when_entered_in_flight_and_is_armable():
    m = Loiter()
    assert m.allows_arming and not m.accepts_guided_targets and not m.user_takeoff
    v = FakeVehicle()
    m.start(v, None)
    assert v.calls == [("hold_here",)]
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    m.start(v, None)
    assert v.calls == []
    assert not m.enter(FakeVehicle(position_ok=False)).ok
