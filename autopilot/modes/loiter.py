"""LOITER (5): hold the present position (no RC: the sticks are centred, so it holds).

The vehicle boots in LOITER (a mode that holds position without a pilot); armable."""
from __future__ import annotations

from autopilot.modes.base import HoldingMode


class Loiter(HoldingMode):
    number = 5
    name = "LOITER"
    allows_arming = True
    summary = "holds the present position and altitude"
