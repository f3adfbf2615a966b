"""BRAKE (17): stop at once and hold where the target is now (ArduCopter's ``mode_brake.cpp``; the
fence's BRAKE action). Not armable."""
from __future__ import annotations

from autopilot.flight import Phase
from autopilot.modes.base import HoldingMode


class Brake(HoldingMode):
    number = 17
    name = "BRAKE"
    summary = "stops the target where it is and holds"

    def start(self, v, previous) -> None:
        if not v.landed or v.flight.phase != Phase.IDLE:
            v.shaper.set_goal(v.shaper.pos)
            v.shaper.vel = [0.0, 0.0, 0.0]
        super().start(v, previous)
