"""CIRCLE: the centre CIRCLE_RADIUS ahead, the turn at CIRCLE_RATE within WPNAV_SPEED/ACCEL, nose in."""
import math

from autopilot.flight import Phase
from autopilot.modes.circle import Circle
from mode_fake import FakeVehicle, sticks


def test_circle_needs_a_position_and_is_not_armable():
    assert not Circle.allows_arming and Circle.is_autopilot
    assert not Circle().enter(FakeVehicle(position_ok=False)).ok and Circle().enter(FakeVehicle()).ok


def test_it_circles_a_centre_ahead_of_the_nose_with_the_nose_in_at_a_ramped_limited_rate():
    v = FakeVehicle()                               # target at (1, 2), nose at 0.5 rad
    m = Circle()
    m.start(v, None)
    cx, cy = 1.0 + 10.0 * math.cos(0.5), 2.0 + 10.0 * math.sin(0.5)
    assert math.isclose(m.centre[0], cx) and math.isclose(m.centre[1], cy)
    rates = []
    for _ in range(1500):                           # 30 s
        m.step(v)
        rates.append(m.rate)
        assert math.isclose(math.hypot(v.shaper.pos[0] - cx, v.shaper.pos[1] - cy), 10.0)
    # CIRCLE_RATE 20 deg/s clockwise, limited to WPNAV_SPEED / r = 0.3 rad/s (3 m/s on 10 m)
    assert math.isclose(rates[-1], -0.3) and rates[0] > -0.01
    ang = math.atan2(v.shaper.pos[1] - cy, v.shaper.pos[0] - cx)
    assert abs(math.remainder(v.flight.yaw - (ang + math.pi), 2 * math.pi)) < 1e-9     # the nose at the centre
    vx, vy, _ = v.shaper.vel_goal
    assert math.isclose(math.hypot(vx, vy), 3.0)


def test_a_pilots_throttle_climbs_and_on_the_ground_it_waits():
    v = FakeVehicle(pilot=sticks(climb=0.7))
    m = Circle()
    m.start(v, None)
    m.step(v)
    assert v.shaper.vel_goal[2] == 0.7
    v = FakeVehicle(landed=True, phase=Phase.IDLE)
    m = Circle()
    m.start(v, None)
    m.step(v)
    assert v.calls == [] and v.shaper.calls == []


def test_the_sticks_steer_the_circle_pitch_the_radius_roll_the_rate():
    """CIRCLE_OPTIONS bit 0 (the default), as ArduCopter's ModeCircle::run: full forward pitch for 1 s
    shrinks the radius by WPNAV_SPEED x 1 s (3 m), full right roll for 2 s adds 2 deg/s; the target
    stays on the circle about the same centre; CIRCLE_OPTIONS 0: the sticks do nothing."""
    v = FakeVehicle()
    m = Circle()
    m.start(v, None)
    centre = m.centre
    v.pilot = sticks(forward=1.0)
    for _ in range(50):
        m.step(v)
    assert math.isclose(m.radius, 7.0) and m.centre == centre
    assert math.isclose(math.hypot(v.shaper.pos[0] - centre[0], v.shaper.pos[1] - centre[1]), 7.0)
    v.pilot = sticks(forward=-0.5)                   # back: wider
    for _ in range(50):
        m.step(v)
    assert math.isclose(m.radius, 8.5)
    v.pilot = sticks(right=1.0)
    for _ in range(100):
        m.step(v)
    assert math.isclose(m.rate_deg, 22.0)
    v.pilot = sticks(right=-1.0)                     # left: slower, never reversing
    for _ in range(2000):
        m.step(v)
    assert m.rate_deg == 0.0
    v.pilot = sticks()                               # released, then left from 0: anticlockwise
    m.step(v)
    v.pilot = sticks(right=-1.0)
    for _ in range(50):
        m.step(v)
    assert m.rate_deg < 0.0
    v = FakeVehicle(pilot=sticks(forward=1.0, right=1.0))
    v.params.set("CIRCLE_OPTIONS", 0, persist=False)
    m = Circle()
    m.start(v, None)
    for _ in range(50):
        m.step(v)
    assert m.radius == 10.0 and m.rate_deg == 20.0
