from autopilot.modes.smart_rtl import SmartRtl
from mode_fake import FakeVehicle


def test_smart_rtl_is_refused_with_its_reason_and_changes_nothing():
    v = FakeVehicle()
    r = SmartRtl().enter(v)
    assert not r.ok and r.reason.startswith("Mode change to SMART_RTL (21) failed: ")
    assert v.calls == [] and v.shaper.calls == []
