"""STABILIZE (0): the pilot's lean and throttle, as ArduCopter's ``mode_stabilize.cpp``: the roll and
pitch sticks are lean angles (ANGLE_MAX, circular limit), the yaw stick a yaw rate (PILOT_Y_RATE), the
throttle stick the motors' throttle itself (mid-stick at MOT_THST_HOVER, ArduCopter's curve; the
thrust tilted with the lean, angle-boosted): no altitude is held, so the canister's weight and its
swing are the pilot's to fly. On the ground the motors idle until the throttle leaves its bottom.

Without a pilot (no GCS on the sticks) it is flown level with the altitude held, as ALT_HOLD with
centred sticks (ArduCopter with SITL's idle receiver would cut the throttle). Armable, needs no
position estimate."""
from __future__ import annotations

from autopilot.modes.base import PilotMode
from mission.status import Severity


class Stabilize(PilotMode):
    number = 0
    name = "STABILIZE"
    allows_arming = True
    requires_position = False
    level_attitude = True
    manual_throttle = True
    summary = "the sticks' lean and yaw rate, the throttle stick is the motors' throttle (no pilot: level, altitude held)"

    def lifts(self, d) -> bool:
        return not d.throttle_zero

    def touched_down(self, d) -> bool:
        return d.throttle_zero

    def take_off(self, v, d) -> None:
        self.fly(v, d)

    def release(self, v) -> None:
        if not v.landed:
            v.say("STABILIZE: no pilot throttle: level, holding the altitude", Severity.WARNING)
        v.hold_here()

    def fly(self, v, d) -> None:
        thrust = d.throttle / float(v.params["MOT_THST_HOVER"]) * v.hover_thrust
        v.fly_pilot(lean=d.lean, thrust=thrust, yaw_rate=d.yaw_rate)

    def watchable(self, v) -> bool:
        return v.pilot is None
