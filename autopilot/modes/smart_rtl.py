"""SMART_RTL (21): return home along the recorded path. The path is not recorded yet: refused (RTL
flies straight home). Not armable, needs a position (as ArduCopter)."""
from __future__ import annotations

from autopilot.modes.base import Unavailable


class SmartRtl(Unavailable):
    number = 21
    name = "SMART_RTL"
    is_autopilot = True
    why = "no recorded path on this vehicle (use RTL)"
    summary = f"refused: {why}"
