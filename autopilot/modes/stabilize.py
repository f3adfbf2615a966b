"""STABILIZE (0): the pilot's angle and throttle. This vehicle has no RC input yet, so without a pilot
throttle it would fall: refused (ALT_HOLD is the pilot-less equivalent). Armable, as in ArduCopter."""
from __future__ import annotations

from autopilot.modes.base import FlightMode
from mission.status import Result


class Stabilize(FlightMode):
    number = 0
    name = "STABILIZE"
    allows_arming = True
    requires_position = False
    summary = "refused: needs RC input (use ALT_HOLD)"

    def enter(self, v) -> Result:
        return Result.unsupported("STABILIZE needs RC input; not offered (use ALT_HOLD)")
