"""The sticks' demands as ArduCopter reads them (autopilot.pilot), with ArduCopter 4.5's defaults."""
from __future__ import annotations

import math

import pytest

from autopilot.params import ParamStore
from autopilot.pilot import climb_rate, demand, expo, horizontal_velocity, lean_angles, motor_throttle, yaw_rate
from autopilot.rc import Sticks

P = ParamStore()
MID = 470 / 970                  # SITL's throttle: 1000..2000 us, dead zone 30 us


def test_full_stick_is_angle_max_with_a_circular_limit_and_pitch_back_is_nose_up():
    amax = math.radians(30.0)
    r, p = lean_angles(1.0, 0.0, amax)
    assert math.isclose(r, amax) and p == 0.0
    r, p = lean_angles(0.0, 0.5, amax)
    assert r == 0.0 and math.isclose(p, -0.5 * amax)                  # pitch stick back: nose up = -theta (FLU)
    r, p = lean_angles(1.0, 1.0, amax)                                 # the corner: limited to ANGLE_MAX in total
    tilt = math.hypot(math.radians(30) / math.sqrt(2), math.radians(30) / math.sqrt(2))
    assert math.isclose(tilt, amax) and math.isclose(r, math.atan(math.cos(-p) * math.tan(amax / math.sqrt(2))))


def test_the_climb_rate_has_thr_dz_around_mid_stick_and_pilot_speed_at_the_ends():
    assert climb_rate(MID, MID, P) == 0.0 and climb_rate(MID + 0.099, MID, P) == 0.0
    assert math.isclose(climb_rate(1.0, MID, P), 2.5)                  # PILOT_SPEED_UP 250 cm/s
    assert math.isclose(climb_rate(0.0, MID, P), -2.5)                 # PILOT_SPEED_DN 0: PILOT_SPEED_UP
    q = ParamStore(overrides={"PILOT_SPEED_DN": 100, "THR_DZ": 0})
    assert math.isclose(climb_rate(0.0, MID, q), -1.0) and climb_rate(MID + 0.01, MID, q) > 0.0
    # MAVProxy's `rc 3 1700`: (1700 - 1030) / 970 = 0.69, above mid + 0.1: climbs at 0.64 m/s
    assert climb_rate(670 / 970, MID, P) == pytest.approx(2.5 * (670 / 970 - MID - 0.1) / (1 - MID - 0.1))


def test_the_yaw_stick_is_pilot_y_rate_clockwise_with_expo():
    assert math.isclose(yaw_rate(1.0, P), -math.radians(202.5))        # right = clockwise = negative ENU
    assert math.isclose(expo(0.5, 0.5), 0.25 / 0.75) and expo(0.5, 0.0) == 0.5 and expo(0.3, 0.96) == 0.3


def test_mid_stick_is_the_hover_throttle_on_arducopters_curve():
    assert math.isclose(motor_throttle(MID, MID, 0.35), 0.35, rel_tol=1e-12)
    assert motor_throttle(0.0, MID, 0.35) == 0.0 and math.isclose(motor_throttle(1.0, MID, 0.35), 1.0)
    assert math.isclose(motor_throttle(MID, MID, 0.5), 0.5)


def test_loiter_flies_the_stick_in_the_noses_frame():
    d = demand(Sticks(0.0, -1.0, MID, 0.0, MID), P)                   # pitch full forward
    assert d.forward == 1.0 and d.horizontal and not d.still
    vx, vy = horizontal_velocity(d, math.pi / 2, 12.5)                 # nose north
    assert abs(vx) < 1e-12 and math.isclose(vy, 12.5)
    d = demand(Sticks(1.0, 0.0, MID, 0.0, MID), P)                    # roll full right, nose north: east
    vx, vy = horizontal_velocity(d, math.pi / 2, 12.5)
    assert math.isclose(vx, 12.5) and abs(vy) < 1e-12
    d = demand(Sticks(1.0, -1.0, MID, 0.0, MID), P)                   # the diagonal: at most LOIT_SPEED
    assert math.isclose(math.hypot(*horizontal_velocity(d, 0.0, 12.5)), 12.5)
    assert demand(Sticks(0.0, 0.0, MID, 0.0, MID), P).still
    assert demand(Sticks(0.0, 0.0, 0.0, 0.0, MID), P).throttle_zero
