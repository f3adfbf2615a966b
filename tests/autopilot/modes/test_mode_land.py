from autopilot.modes.land import Land
from mode_fake import FakeVehicle


def test_land_descends_where_it_is_without_needing_a_position():
    v = FakeVehicle()
    Land().start(v, None)
    assert v.calls == [("begin_land", None)]
    assert not Land.allows_arming and not Land.requires_position
    assert Land().enter(FakeVehicle(position_ok=False)).ok
