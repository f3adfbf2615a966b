"""ALT_HOLD (2): hold the altitude, level attitude (no RC: centred sticks), no position hold, so the
vehicle drifts with the wind; armable, needs no position estimate.

Leaving it, the target moves to where the vehicle drifted (x/y of the estimate, the held altitude), so
that the next mode holds, returns or lands from there, not from where ALT_HOLD was entered."""
from __future__ import annotations

from autopilot.flight import Phase
from autopilot.modes.base import HoldingMode


class AltHold(HoldingMode):
    number = 2
    name = "ALT_HOLD"
    allows_arming = True
    requires_position = False
    level_attitude = True
    summary = "level attitude, altitude held; drifts with the wind (centred sticks)"

    def exit(self, v, following) -> None:
        if not v.landed or v.flight.phase != Phase.IDLE:
            est = v.estimate
            v.shaper.reset((est.pos[0], est.pos[1], v.shaper.pos[2]))
