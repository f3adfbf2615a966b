"""AUTO_RTL (27): the mission flown from its landing sequence. As ArduCopter's (``ModeAuto``'s
``jump_to_landing_sequence_auto_RTL``, "AUTO in disguise"): entering jumps to the mission's DO_LAND_START
nearest to the vehicle (its location, or the next navigation item's; ``MissionExecutor.landing_start``)
and flies the mission from there, reporting mode 27; without one it is refused ("Mode change to AUTO
RTL failed: No landing sequence found"). DO_LAND_START (MAVProxy's ``land``) and DO_SET_MODE 27 enter
it. Not armable. It stays AUTO_RTL until the mode changes (ArduCopter returns to AUTO if the mission
is moved out of the landing sequence by hand)."""
from __future__ import annotations

from autopilot.modes.auto import Auto, can_start
from mission.status import Result, Severity

NO_SEQUENCE = "Mode change to AUTO RTL failed: No landing sequence found"


class AutoRtl(Auto):
    number = 27
    name = "AUTO_RTL"
    summary = "flies the mission from its nearest DO_LAND_START (DO_LAND_START, MAVProxy `land`)"

    def _start_seq(self, v):
        ex = v.executor
        return None if ex is None else ex.landing_start(v.estimate.pos)

    def enter(self, v) -> Result:
        r = super(Auto, self).enter(v)
        if not r.ok:
            return r
        seq = self._start_seq(v)
        if seq is None:
            v.say("Unable to start landing sequence", Severity.WARNING)
            return Result.failed(NO_SEQUENCE)
        if not can_start(v, seq):
            return Result.failed("Mode change to AUTO RTL failed: on the ground, the landing sequence has "
                                 "no take-off")
        return Result.accepted()

    def start(self, v, previous) -> None:
        seq = self._start_seq(v)
        if seq is not None:
            v.say("Landing sequence start", Severity.INFO)
            v.executor.start(seq)
