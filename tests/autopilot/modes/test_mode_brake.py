from autopilot.flight import Phase
from autopilot.modes.brake import Brake
from mode_fake import FakeVehicle


def test_brake_stops_the_target_where_it_is_and_holds():
    v = FakeVehicle()
    here = tuple(v.shaper.pos)
    Brake().start(v, None)
    assert v.shaper.calls == [("set_goal", here)] and v.shaper.vel == [0.0, 0.0, 0.0]
    assert v.calls == [("hold_here",)]


def test_brake_on_the_ground_does_nothing_and_is_not_armable():
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    Brake().start(v, None)
    assert v.shaper.calls == [] and v.calls == [] and v.shaper.vel != [0.0, 0.0, 0.0]
    assert not Brake.allows_arming
