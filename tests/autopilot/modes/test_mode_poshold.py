"""POSHOLD: the pilot's lean; released, it brakes (a growing lean) and holds the position."""
import math

from autopilot.modes.poshold import PosHold
from mode_fake import FakeVehicle, sticks


def test_poshold_is_armable_stick_flown_and_needs_a_position():
    m = PosHold()
    assert m.allows_arming and m.stick_flown and not m.level_attitude
    assert not m.enter(FakeVehicle(position_ok=False)).ok and m.enter(FakeVehicle()).ok


def test_the_sticks_lean_it_and_released_it_brakes_from_its_velocity_then_holds():
    v = FakeVehicle(pilot=sticks(roll=0.2, right=0.5, climb=0.3))
    m = PosHold()
    m.step(v)
    assert v.calls == [("fly_pilot", {"lean": (0.2, 0.0), "climb": 0.3, "yaw_rate": 0.0})]
    v.pilot = sticks()
    m.step(v)                                     # the brake starts where the vehicle is, at its velocity
    assert v.shaper.calls[-1] == ("reset", (3.0, 4.0, 5.0), (0.5, -0.3, 0.0))
    brake = v.calls[-1][1]
    assert brake.get("lean") is None and brake["speeds"][3] == 0.0       # the brake's lean starts at 0
    v.time_s += 1.0
    m.step(v)                                     # ... and grows at PHLD_BRAKE_RATE (8 deg/s)
    assert math.isclose(v.calls[-1][1]["speeds"][3], 9.80665 * math.tan(math.radians(8.0)))
    v.time_s += 10.0
    m.step(v)                                     # ... up to PHLD_BRAKE_ANGLE (30 deg)
    assert math.isclose(v.calls[-1][1]["speeds"][3], 9.80665 * math.tan(math.radians(30.0)))
    assert not m.watchable(v)
    v.shaper.vel = [0.0, 0.0, 0.0]
    m.step(v)
    assert v.calls[-1] == ("hold_here",) and m.watchable(v)
