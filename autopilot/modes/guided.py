"""GUIDED (4): fly the GCS's targets (SET_POSITION_TARGET_*, DO_REPOSITION) and its take-off.

As ArduCopter's ``mode_guided.cpp``: armable, takes a GCS NAV_TAKEOFF, holds the present target when
entered in flight; the targets themselves are kept inside the flight envelope by the vehicle
(:mod:`mission.bounds`)."""
from __future__ import annotations

from autopilot.modes.base import HoldingMode


class Guided(HoldingMode):
    number = 4
    name = "GUIDED"
    allows_arming = True
    accepts_guided_targets = True
    user_takeoff = True
    summary = "flies the GCS's position/velocity targets and take-off; holds when entered in flight"
