"""ALT_HOLD (2): the pilot's lean with the altitude held, as ArduCopter's ``mode_althold.cpp``: roll
and pitch sticks are lean angles (ANGLE_MAX), the throttle stick a climb rate (PILOT_SPEED_UP above
mid-stick, PILOT_SPEED_DN below, THR_DZ around it holds; PILOT_ACCEL_Z), the yaw stick a yaw rate. No
position is held, so it drifts with the wind. Centred sticks, or no pilot: level, altitude held.
Armable, needs no position estimate.

Leaving it, the target moves to where the vehicle drifted (x/y of the estimate, the held altitude), so
that the next mode holds, returns or lands from there, not from where ALT_HOLD was entered."""
from __future__ import annotations

from autopilot.flight import Phase
from autopilot.modes.base import PilotMode


class AltHold(PilotMode):
    number = 2
    name = "ALT_HOLD"
    allows_arming = True
    requires_position = False
    level_attitude = True
    summary = "the sticks' lean, climb rate and yaw rate; altitude held, drifts with the wind (centred: level)"

    def fly(self, v, d) -> None:
        if d.still:
            if v.flight.target == "pilot":
                v.hold_here()
            return
        v.fly_pilot(lean=d.lean, climb=d.climb, yaw_rate=d.yaw_rate)

    def exit(self, v, following) -> None:
        if not v.landed or v.flight.phase != Phase.IDLE:
            est = v.estimate
            v.shaper.reset((est.pos[0], est.pos[1], v.shaper.pos[2]))
