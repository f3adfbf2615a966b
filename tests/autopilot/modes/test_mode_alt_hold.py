from autopilot.flight import Phase
from autopilot.modes.alt_hold import AltHold
from mode_fake import FakeVehicle


def test_alt_hold_flies_level_needs_no_position_and_is_armable():
    m = AltHold()
    assert m.level_attitude and m.allows_arming and not m.requires_position
    assert m.enter(FakeVehicle(position_ok=False)).ok


def test_leaving_it_the_target_moves_to_where_the_vehicle_drifted():
    v = FakeVehicle()
    z = v.shaper.pos[2]
    AltHold().exit(v, None)
    assert v.shaper.calls == [("reset", (3.0, 4.0, z))]      # the estimate's x/y, the held altitude
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    AltHold().exit(v, None)
    assert v.shaper.calls == []


def test_entered_in_flight_it_holds():
    v = FakeVehicle()
    AltHold().start(v, None)
    assert v.calls == [("hold_here",)]
