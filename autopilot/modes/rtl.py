"""RTL (6): climb to RTL_ALT, return over home at RTL_SPEED, loiter RTL_LOIT_TIME, land (the one RTL of
:mod:`autopilot.flight`, also flown by the failsafes and a mission's RETURN_TO_LAUNCH). Not armable."""
from __future__ import annotations

from autopilot.modes.base import FlightMode


class Rtl(FlightMode):
    number = 6
    name = "RTL"
    is_autopilot = True
    summary = "climbs to RTL_ALT, returns home, loiters RTL_LOIT_TIME, lands"

    def start(self, v, previous) -> None:
        v.begin_rtl()
