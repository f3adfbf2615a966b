"""CIRCLE (7): circle a centre at CIRCLE_RADIUS and CIRCLE_RATE. Not flown yet: refused. Not armable,
needs a position (as ArduCopter)."""
from __future__ import annotations

from autopilot.modes.base import Unavailable


class Circle(Unavailable):
    number = 7
    name = "CIRCLE"
    is_autopilot = True
    why = "not offered on this vehicle yet"
    summary = f"refused: {why}"
