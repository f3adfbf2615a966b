from autopilot.modes.stabilize import Stabilize
from mode_fake import FakeVehicle


def test_stabilize_is_refused_without_rc_with_the_reason():
    r = Stabilize().enter(FakeVehicle())
    assert not r.ok and r.code == "unsupported" and "needs RC input" in r.reason
    assert Stabilize.allows_arming and not Stabilize.requires_position
