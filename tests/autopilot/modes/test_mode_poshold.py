from autopilot.modes.poshold import PosHold
from mode_fake import FakeVehicle


def test_poshold_is_refused_with_its_reason_and_changes_nothing():
    v = FakeVehicle()
    r = PosHold().enter(v)
    assert not r.ok and r.reason.startswith("Mode change to POSHOLD (16) failed: ")
    assert v.calls == [] and v.shaper.calls == []
