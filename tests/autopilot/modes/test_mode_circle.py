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
