"""POSHOLD (16): the pilot's lean, and a hold once the sticks are released, as ArduCopter's
``mode_poshold.cpp``: the roll and pitch sticks lean the vehicle as in ALT_HOLD (ANGLE_MAX); released,
it brakes (the brake's deceleration grows with a lean ramped at PHLD_BRAKE_RATE up to PHLD_BRAKE_ANGLE)
and then holds the position where it stopped. The throttle stick is a climb rate, the yaw stick a yaw
rate, as in ALT_HOLD. No pilot: it holds. Armable, needs a position (as ArduCopter)."""
from __future__ import annotations

import math

from autopilot.modes.base import PilotMode
from autopilot.modes.loiter import pilot_speeds, stopped
from autopilot.pilot import GRAVITY_MSS


class PosHold(PilotMode):
    number = 16
    name = "POSHOLD"
    allows_arming = True
    summary = "the sticks' lean, climb and yaw rate; released, it brakes and holds the position"

    def __init__(self):
        self.brake_since: float | None = None   # s, when the present brake began

    def _brake_accel(self, v) -> float:
        """m/s^2: g tan(lean) of the brake's ramped lean."""
        p = v.params
        lean = min(p.si("PHLD_BRAKE_RATE") * (v.time_s - self.brake_since), p.si("PHLD_BRAKE_ANGLE"))
        return GRAVITY_MSS * math.tan(lean)

    def fly(self, v, d) -> None:
        f = v.flight
        if d.horizontal:
            self.brake_since = None
            v.fly_pilot(lean=d.lean, climb=d.climb, yaw_rate=d.yaw_rate)
            return
        if f.target == "pilot" and f.attitude is not None:      # the sticks just released: brake
            est = v.estimate
            v.shaper.reset((est.pos[0], est.pos[1], v.shaper.pos[2]), (est.vel[0], est.vel[1], v.shaper.vel[2]))
            self.brake_since = v.time_s
        if f.target != "pilot" and d.still:
            return
        if d.still and stopped(v):
            self.brake_since = None
            v.hold_here()
            return
        accel = self._brake_accel(v) if self.brake_since is not None else v.params.si("LOIT_BRK_ACCEL")
        v.fly_pilot(climb=d.climb, yaw_rate=d.yaw_rate, speeds=pilot_speeds(v, accel))
