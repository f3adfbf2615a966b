"""What the pilot's sticks ask for, as ArduCopter's modes read them (``Mode::get_pilot_desired_*``,
``rc_input_to_roll_pitch``, ``AC_Loiter``, ``mode_poshold.cpp``), and the parameter rows of the
stick-flown modes.

:func:`demand` turns the sticks (:class:`autopilot.rc.Sticks`) into a :class:`Demand`: lean angles
(roll and pitch stick times ANGLE_MAX, circular limit, lateral tilt to Euler roll), a climb rate (the
throttle stick around mid with THR_DZ: PILOT_SPEED_UP above, PILOT_SPEED_DN below), a yaw rate
(PILOT_Y_RATE with PILOT_Y_EXPO), the motor throttle of a manual-throttle mode (mid-stick at
MOT_THST_HOVER with ArduCopter's expo curve) and the horizontal stick for LOITER's velocity.

Frames here: angles in the project's FLU/ENU convention (roll positive right-wing-down, pitch
positive nose-down, yaw rate positive anticlockwise); the sticks' (ArduPilot's) signs are: roll right,
pitch back (nose up) and yaw right (clockwise) positive.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.rc import Sticks
from mission.params import P, ParamDef

GRAVITY_MSS = 9.80665        # m/s^2, what a lean angle's acceleration is reckoned with (ArduPilot's GRAVITY_MSS)

PILOT_PARAMS: list[ParamDef] = [
    P("PILOT_SPEED_DN", "float", 0, 0, 500, "cm/s", "Pilot descent rate at full down throttle in ALT_HOLD, LOITER, POSHOLD (0 = PILOT_SPEED_UP)"),
    P("PILOT_ACCEL_Z", "float", 250, 50, 500, "cm/s/s", "Vertical acceleration of the pilot's climb and descent"),
    P("PILOT_Y_RATE", "float", 202.5, 1, 500, "deg/s", "Yaw rate at full yaw stick"),
    P("PILOT_Y_EXPO", "float", 0, -0.5, 1.0, "", "Yaw stick expo (0 linear; ArduPilot's input_expo)"),
    P("THR_DZ", "int", 100, 0, 300, "", "Throttle dead zone around mid-stick in thousandths of the stick's travel: within it the altitude holds"),
    P("MOT_THST_HOVER", "float", 0.35, 0.125, 0.6875, "", "Motor throttle at mid-stick in STABILIZE: mid-stick holds the frame with its empty canister (ArduCopter learns it in flight; here it is fixed, so a filled canister needs more stick)"),
    P("LOIT_SPEED", "float", 500, 20, 3500, "cm/s", "LOITER: horizontal speed at full stick (ArduCopter 1250: lower here for the slung canister, as WPNAV_SPEED)"),
    P("LOIT_ACC_MAX", "float", 250, 100, 981, "cm/s/s", "LOITER: horizontal acceleration towards the stick's speed (ArduCopter 500)"),
    P("LOIT_BRK_ACCEL", "float", 150, 25, 250, "cm/s/s", "LOITER: deceleration when the sticks are released, before it holds (ArduCopter 250; here WPNAV_ACCEL's 150)"),
    P("PHLD_BRAKE_RATE", "int", 8, 4, 12, "deg/s", "POSHOLD: rate at which the brake's lean grows once the sticks are released"),
    P("PHLD_BRAKE_ANGLE", "int", 3000, 2000, 4500, "cdeg", "POSHOLD: the brake's largest lean"),
]


class Demand(NamedTuple):
    """What the sticks ask for this tick (see the module doc for the frames)."""

    lean: tuple[float, float]   # rad, (roll, pitch) to fly (ALT_HOLD, POSHOLD, STABILIZE)
    climb: float                # m/s up
    yaw_rate: float             # rad/s, ENU (anticlockwise positive)
    throttle: float             # 0..1 motor throttle (STABILIZE)
    forward: float              # -1..1, the horizontal stick forward (LOITER)
    right: float                # -1..1, ... to the right
    throttle_zero: bool         # the throttle stick at its bottom (ArduCopter's ap.throttle_zero)

    @property
    def horizontal(self) -> bool:
        """A roll or pitch stick is out of its dead zone."""
        return self.forward != 0.0 or self.right != 0.0

    @property
    def still(self) -> bool:
        """Every stick in its dead zone: nothing to fly but a hold."""
        return not self.horizontal and self.climb == 0.0 and self.yaw_rate == 0.0


def lean_angles(roll: float, pitch: float, angle_max: float) -> tuple[float, float]:
    """(roll, pitch) rad FLU from the sticks (-1..1): ``rc_input_to_roll_pitch`` with the circular
    limit at ``angle_max`` (rad, at most 85 deg) and the lateral tilt converted to an Euler roll."""
    amax = min(angle_max, math.radians(85.0))
    r, p = roll * amax, pitch * amax
    total = math.hypot(r, p)
    if total > amax:
        r, p = r * amax / total, p * amax / total
    r = math.atan(math.cos(p) * math.tan(r))
    return r + 0.0, -p + 0.0              # pitch back = nose up = negative FLU pitch (+ 0.0: no -0.0)


def climb_rate(throttle: float, mid: float, params) -> float:
    """m/s: ``get_pilot_desired_climb_rate``: within THR_DZ of ``mid`` 0; above it up to PILOT_SPEED_UP,
    below down to PILOT_SPEED_DN (0: PILOT_SPEED_UP) at the stick's ends (``throttle`` 0..1)."""
    dz = min(max(float(params["THR_DZ"]), 0.0), 400.0) / 1000.0
    thr = min(max(throttle, 0.0), 1.0)
    top, bottom = mid + dz, mid - dz
    if thr > top:
        return params.si("PILOT_SPEED_UP") * (thr - top) / (1.0 - top)
    if thr < bottom:
        down = params.si("PILOT_SPEED_DN") or abs(params.si("PILOT_SPEED_UP"))
        return down * (thr - bottom) / bottom
    return 0.0


def expo(x: float, e: float) -> float:
    """ArduPilot's ``input_expo``: (1 - e) x / (1 - e |x|), x in -1..1 (e >= 0.95: linear)."""
    x = min(max(x, -1.0), 1.0)
    return (1.0 - e) * x / (1.0 - e * abs(x)) if e < 0.95 else x


def yaw_rate(yaw: float, params) -> float:
    """rad/s ENU: ``get_pilot_desired_yaw_rate``: PILOT_Y_RATE at full stick with PILOT_Y_EXPO; the
    stick right (clockwise) is a negative ENU rate."""
    return -params.si("PILOT_Y_RATE") * expo(yaw, float(params["PILOT_Y_EXPO"])) + 0.0


def motor_throttle(throttle: float, mid: float, hover: float) -> float:
    """0..1: ``get_pilot_desired_throttle``: the stick (0..1, ``mid`` where mid-stick reads) normalised
    around mid, then ArduCopter's expo curve that puts mid-stick at the hover throttle ``hover``."""
    thr_mid = min(max(hover, 0.1), 0.9)
    mid = mid if mid > 0.0 else 0.5
    thr = min(max(throttle, 0.0), 1.0)
    t = thr * 0.5 / mid if thr < mid else 0.5 + (thr - mid) * 0.5 / (1.0 - mid)
    e = min(max(-(thr_mid - 0.5) / 0.375, -0.5), 1.0)
    return t * (1.0 - e) + e * t * t * t


def demand(s: Sticks, params) -> Demand:
    """The :class:`Demand` of the sticks ``s`` (parameters: ANGLE_MAX, THR_DZ, PILOT_*, MOT_THST_HOVER)."""
    return Demand(lean_angles(s.roll, s.pitch, params.si("ANGLE_MAX")), climb_rate(s.throttle, s.throttle_mid, params),
                  yaw_rate(s.yaw, params), motor_throttle(s.throttle, s.throttle_mid, float(params["MOT_THST_HOVER"])),
                  -s.pitch + 0.0, s.roll, s.throttle <= 0.0)


def horizontal_velocity(d: Demand, psi: float, speed: float) -> tuple[float, float]:
    """m/s ENU: LOITER's target velocity: the horizontal stick times ``speed`` (LOIT_SPEED) in the
    frame of the heading ``psi`` (rad ENU), its length at most ``speed``."""
    f, r = d.forward, d.right
    n = math.hypot(f, r)
    if n > 1.0:
        f, r = f / n, r / n
    c, s = math.cos(psi), math.sin(psi)
    return speed * (f * c + r * s), speed * (f * s - r * c)
