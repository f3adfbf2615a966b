from autopilot.modes.circle import Circle
from mode_fake import FakeVehicle


def test_circle_is_refused_with_its_reason_and_changes_nothing():
    v = FakeVehicle()
    r = Circle().enter(v)
    assert not r.ok and r.reason.startswith("Mode change to CIRCLE (7) failed: ")
    assert v.calls == [] and v.shaper.calls == []
