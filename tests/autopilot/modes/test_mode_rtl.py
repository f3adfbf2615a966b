from autopilot.modes.rtl import Rtl
from mode_fake import FakeVehicle


def test_rtl_starts_the_return_and_is_not_armable():
    v = FakeVehicle()
    Rtl().start(v, None)
    assert v.calls == [("begin_rtl",)]
    assert not Rtl.allows_arming and Rtl.requires_position
    assert not Rtl().enter(FakeVehicle(position_ok=False)).ok
