"""Where the nose points while a mode flies: ArduCopter's "auto yaw" for GUIDED and AUTO (``AutoYaw`` in
``ArduCopter/autoyaw.cpp``): a CONDITION_YAW turn (:class:`Turn`) and a region of interest
(:class:`FaceRoi`, DO_SET_ROI_LOCATION / DO_SET_ROI; DO_SET_ROI_NONE clears it). Without one the yaw is
held (ArduCopter's default with WP_YAW_BEHAVIOR 0; this vehicle has no "face the next waypoint").

The navigation phases (:class:`autopilot.flight.FlightPhases`) step the present one every navigation
tick and fly its yaw; a new phase (a mode's start, take-off, land, RTL) drops it, as the modes'
``init`` reset ArduCopter's auto yaw; a GUIDED target that brings its own yaw or yaw rate replaces it.
ENU radians (yaw psi from East, anticlockwise), simulation seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from mission.status import Result
from physics.geometry import wrap_pi

#: rad/s, the fastest a CONDITION_YAW turns: ArduCopter's default ATC_SLEW_YAW (6000 cdeg/s), the limit
#: of AutoYaw::set_fixed_yaw's turn rate (a rate of 0 asks for it)
YAW_SLEW_MAX = math.radians(60.0)
ROI_MIN_DISTANCE_M = 0.5   # closer to the region of interest than this, the yaw is held (bearing undefined)


@dataclass(frozen=True)
class Turn:
    """A CONDITION_YAW in progress: from ``start`` (rad) by ``offset`` (rad, positive anticlockwise) at
    ``rate`` rad/s, begun at ``t0`` s."""

    start: float
    offset: float
    rate: float
    t0: float

    def yaw(self, t: float, pos=None) -> float:
        turned = min(abs(self.offset), self.rate * max(0.0, t - self.t0))
        return float(wrap_pi(self.start + math.copysign(turned, self.offset)))

    def done(self, t: float) -> bool:
        return self.rate * (t - self.t0) >= abs(self.offset)


@dataclass(frozen=True)
class FaceRoi:
    """Point the nose at the region of interest (``east``, ``north``, m); ``last``: the yaw held when
    the vehicle is over it."""

    east: float
    north: float
    last: float

    def yaw(self, t: float, pos) -> float:
        dx, dy = self.east - float(pos[0]), self.north - float(pos[1])
        if math.hypot(dx, dy) < ROI_MIN_DISTANCE_M:
            return self.last
        return math.atan2(dy, dx)

    def done(self, t: float) -> bool:
        return False


Heading = Turn | FaceRoi


def turn(now_yaw: float, yaw: float, rate: float, direction: int, relative: bool, t: float) -> Turn:
    """The :class:`Turn` of a CONDITION_YAW (:class:`mission.nav.YawRequest`) from the yaw flown now
    (``now_yaw``): ``relative`` by ``yaw``, else to ``yaw`` the shorter way, or all the way round
    anticlockwise (``direction`` +1) or clockwise (-1) as AutoYaw::set_fixed_yaw; at ``rate`` rad/s,
    0 or more than :data:`YAW_SLEW_MAX` meaning the latter."""
    if relative:
        offset = float(yaw)
    else:
        offset = float(wrap_pi(yaw - now_yaw))
        if direction > 0 and offset < 0.0:
            offset += 2.0 * math.pi
        elif direction < 0 and offset > 0.0:
            offset -= 2.0 * math.pi
    r = YAW_SLEW_MAX if not (0.0 < rate < YAW_SLEW_MAX) else float(rate)
    return Turn(float(now_yaw), offset, r, float(t))


def _flying_auto_yaw(v) -> bool:
    return v.flying and v.flight_mode.auto_yaw


def condition_yaw(v, req) -> Result:
    """CONDITION_YAW (a :class:`mission.nav.YawRequest`, checked) on the vehicle ``v`` (a ModeContext):
    accepted, as ArduCopter accepts it in any mode; the nose turns in the modes that fly the auto yaw
    (``FlightMode.auto_yaw``: GUIDED, AUTO, AUTO_RTL) while flying, from the yaw flown now."""
    if _flying_auto_yaw(v):
        f = v.flight
        now = f.yaw if f.yaw is not None else float(v.estimate.euler[2])
        v.heading = turn(now, req.yaw, req.rate, req.turn, req.relative, v.time_s)
    return Result.accepted()


def set_roi(v, point) -> Result:
    """DO_SET_ROI_LOCATION / DO_SET_ROI (``point``: (east, north) m) or DO_SET_ROI_NONE (None) on the
    vehicle ``v``: accepted in any mode as ArduCopter; in a mode that flies the auto yaw the nose follows
    the point from now on (or, cleared, holds the yaw it has)."""
    if point is None:
        if isinstance(v.heading, FaceRoi):
            v.heading = None
        return Result.accepted()
    if _flying_auto_yaw(v):
        f = v.flight
        v.heading = FaceRoi(float(point[0]), float(point[1]),
                            f.yaw if f.yaw is not None else float(v.estimate.euler[2]))
    return Result.accepted()
