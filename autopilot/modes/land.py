"""LAND (9): descend where the target is (LAND_SPEED_HIGH above LAND_ALT_LOW, LAND_SPEED below) and
disarm after touch-down. Needs no position estimate; not armable."""
from __future__ import annotations

from autopilot.modes.base import FlightMode


class Land(FlightMode):
    number = 9
    name = "LAND"
    is_autopilot = True
    requires_position = False
    summary = "descends where it is and disarms on touch-down"

    def start(self, v, previous) -> None:
        v.begin_land()
