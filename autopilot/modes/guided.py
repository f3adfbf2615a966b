"""GUIDED (4): fly the GCS's targets (SET_POSITION_TARGET_*, DO_REPOSITION) and its take-off
(:func:`takeoff` and :func:`fly_target`: a GCS's take-off and targets in any mode that takes them).

As ArduCopter's ``mode_guided.cpp``: armable, takes a GCS NAV_TAKEOFF, holds the present target when
entered in flight; the targets themselves are kept inside the flight envelope by the vehicle
(:mod:`mission.bounds`)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from autopilot.flight import Phase
from autopilot.modes.base import HoldingMode
from mission import bounds
from mission.status import Result, Severity
from physics.geometry import wrap_pi

if TYPE_CHECKING:
    from autopilot.interface import AttitudeTarget, PositionTarget


class Guided(HoldingMode):
    number = 4
    name = "GUIDED"
    is_autopilot = True
    allows_arming = True
    accepts_guided_targets = True
    user_takeoff = True
    auto_yaw = True
    summary = "flies the GCS's position/velocity targets and take-off; holds when entered in flight"


def takeoff(v, alt_m: float) -> Result:
    """A GCS take-off (NAV_TAKEOFF) in a mode that takes one: param7 is the altitude above home, flown
    as given (ArduCopter's Mode::do_user_takeoff); one at or below the vehicle is refused
    (PILOT_TKOFF_ALT is the pilot's throttle take-off, not this)."""
    if not math.isfinite(alt_m):
        return Result.denied("take-off altitude is not a number")
    if not v.flight_mode.user_takeoff:
        return Result.denied(f"Takeoff needs GUIDED mode (now {v.flight_mode.name})")
    if not v.armed:
        return Result.denied("Takeoff: not armed")
    if not v.landed or v.flight.phase != Phase.IDLE:
        return Result.denied("Takeoff: already flying")
    alt = float(alt_m)
    here = float(v.estimate.pos[2]) - v.home[2]
    if alt <= here:
        return Result.failed(f"Takeoff: altitude {alt:g} m is not above the vehicle ({here:.1f} m above home)")
    problem = bounds.altitude_problem(alt, v.params)
    if problem:
        return Result.denied(f"Takeoff refused: {problem}")
    v.begin_takeoff(alt)
    v.say(f"Takeoff to {alt:.1f} m")
    return Result.accepted()


def fly_target(v, target: "PositionTarget") -> Result:
    """A GCS position or velocity target (SET_POSITION_TARGET_*, DO_REPOSITION) in a mode that takes
    them, inside the flight envelope (:mod:`mission.bounds`), with its yaw or yaw rate."""
    if not v.flight_mode.accepts_guided_targets:
        return Result.denied(f"Position target ignored: needs GUIDED mode (now {v.flight_mode.name})")
    if not v.flying:
        return Result.temporarily_rejected("Position target ignored: not flying (take off first)")
    vals = [x for x in (target.pos_enu or ()) + (target.vel_enu or ())]
    if any(not math.isfinite(x) for x in vals):
        return Result.denied("target has NaN or infinite values")
    problem = ""
    if target.pos_enu is not None:
        problem = bounds.target_problem(target.pos_enu, v.home, v.params)
    elif target.vel_enu is not None:
        problem = bounds.velocity_problem(target.vel_enu)
    if problem:
        return Result.denied(f"target refused: {problem}")
    if target.pos_enu is not None:
        v.shaper.set_goal(target.pos_enu)
        clear = v.shore_clearance(target.pos_enu)
        if clear < 0.0:     # accepted, as ArduCopter would (it has no map of the banks), but said
            v.say(f"Target near the shore: the frame would touch the bank there ({-clear:.2f} m into it); "
                  f"keep farther from the shore or higher", Severity.WARNING)
    elif target.vel_enu is not None:
        v.shaper.set_velocity(target.vel_enu)
    f = v.flight
    kind = "position" if target.pos_enu is not None else ("velocity" if target.vel_enu is not None else f.target)
    if f.target and kind != f.target:
        v.heading = None       # ArduCopter's GUIDED sub-mode change resets the auto yaw (CONDITION_YAW, ROI)
    f.phase = Phase.FLY
    f.target = kind
    f.attitude = None
    if target.yaw is not None and math.isfinite(target.yaw):
        f.yaw = float(wrap_pi(target.yaw))
        f.yaw_rate = None
        v.heading = None
    elif target.yaw_rate is not None and math.isfinite(target.yaw_rate):
        f.yaw_rate = target.yaw_rate
        f.yaw = None
        v.heading = None
    return Result.accepted()


def climb_rate(thrust: float, params) -> float:
    """m/s: SET_ATTITUDE_TARGET's thrust as ArduCopter's GUIDED reads it (GUID_OPTIONS bit 3 clear): a
    climb rate, 0.5 holding the altitude, 1 climbing at WPNAV_SPEED_UP, 0 descending at WPNAV_SPEED_DN
    (``handle_message_set_attitude_target``); the thrust clipped to 0..1."""
    thr = min(1.0, max(0.0, float(thrust)))
    if thr > 0.5:
        return (thr - 0.5) * 2.0 * params.si("WPNAV_SPEED_UP")
    return -(0.5 - thr) * 2.0 * params.si("WPNAV_SPEED_DN")


def fly_attitude(v, target: "AttitudeTarget") -> Result:
    """A GCS attitude target (SET_ATTITUDE_TARGET) in GUIDED, as ArduCopter's angle control: the roll and
    pitch (limited to ANGLE_MAX), the yaw or yaw rate, the altitude moved by the thrust's climb rate
    (:func:`climb_rate`); GUID_TIMEOUT without a new target levels the vehicle and holds its altitude.
    On the ground the motors stay at idle until a target climbs (then it takes off on it)."""
    if not v.flight_mode.accepts_guided_targets:
        return Result.denied(f"Attitude target ignored: needs GUIDED mode (now {v.flight_mode.name})")
    if not v.armed:
        return Result.temporarily_rejected("Attitude target ignored: not armed")
    vals = (target.phi, target.theta, target.thrust) + tuple(x for x in (target.psi, target.yaw_rate) if x is not None)
    if not all(math.isfinite(x) for x in vals):
        return Result.denied("Attitude target ignored: NaN or infinite values")
    climb = climb_rate(target.thrust, v.params)
    if v.landed and v.flight.phase == Phase.IDLE and climb <= 0.0:
        return Result.accepted()                    # ArduCopter's ground handling: idle until it climbs
    lim = v.params.si("ANGLE_MAX")
    phi, theta = float(target.phi), float(target.theta)
    tilt = math.hypot(phi, theta)
    if tilt > lim:
        phi, theta = phi * lim / tilt, theta * lim / tilt
    v.begin_attitude(phi, theta, None if target.psi is None else float(wrap_pi(target.psi)), target.yaw_rate, climb)
    return Result.accepted()
