"""POSHOLD (16): the pilot's sticks lean the vehicle, releasing them brakes and holds position.
Without RC input there is nothing to fly it with: refused. Armable, needs a position (as ArduCopter)."""
from __future__ import annotations

from autopilot.modes.base import Unavailable


class PosHold(Unavailable):
    number = 16
    name = "POSHOLD"
    allows_arming = True
    why = "needs RC input (the sticks fly it; use LOITER)"
    summary = f"refused: {why}"
