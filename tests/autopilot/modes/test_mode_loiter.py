"""LOITER: holds; the sticks are a velocity in the nose's frame, released it brakes, then holds."""
import math

from autopilot.flight import Phase
from autopilot.modes.loiter import Loiter
from mode_fake import FakeVehicle, sticks


def test_loiter_holds_when_entered_in_flight_and_is_armable():
    m = Loiter()
    assert m.allows_arming and not m.accepts_guided_targets and not m.user_takeoff and m.stick_flown
    v = FakeVehicle()
    m.start(v, None)
    assert v.calls == [("hold_here",)]
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    m.start(v, None)
    assert v.calls == []
    assert not m.enter(FakeVehicle(position_ok=False)).ok


def test_the_sticks_are_a_velocity_in_the_frame_of_the_nose():
    v = FakeVehicle(pilot=sticks(forward=0.5, climb=0.4, yaw_rate=0.1))       # heading 0.5 rad (ENU)
    Loiter().step(v)
    (_, kw), = v.calls
    speed = v.params.si("LOIT_SPEED")
    assert math.isclose(kw["vel_xy"][0], 0.5 * speed * math.cos(0.5)) and math.isclose(kw["vel_xy"][1], 0.5 * speed * math.sin(0.5))
    assert kw["climb"] == 0.4 and kw["yaw_rate"] == 0.1
    assert kw["speeds"] == (5.0, 2.5, 2.5, 2.5, 2.5)      # LOIT_SPEED, PILOT_SPEED_UP/DN, LOIT_ACC_MAX, PILOT_ACCEL_Z
    v.calls.clear()
    v.pilot = sticks(right=1.0)                           # right of a nose at 0.5 rad
    Loiter().step(v)
    vx, vy = v.calls[0][1]["vel_xy"]
    assert math.isclose(vx, speed * math.sin(0.5)) and math.isclose(vy, -speed * math.cos(0.5))


def test_released_it_brakes_at_loit_brk_accel_then_holds_where_it_stopped():
    v = FakeVehicle(pilot=sticks(forward=1.0))
    m = Loiter()
    m.step(v)
    v.pilot = sticks()
    m.step(v)
    assert v.calls[-1][0] == "fly_pilot" and v.calls[-1][1]["speeds"][3] == 1.5     # braking (LOIT_BRK_ACCEL)
    assert not m.watchable(v)
    v.shaper.vel = [0.0, 0.0, 0.0]
    m.step(v)
    assert v.calls[-1] == ("hold_here",) and m.watchable(v)
