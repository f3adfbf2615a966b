"""LOITER (5): hold the position; the pilot's sticks move it, as ArduCopter's ``mode_loiter.cpp``
(``AC_Loiter``): the roll and pitch sticks are a horizontal velocity in the nose's frame (LOIT_SPEED at
full stick, reached at LOIT_ACC_MAX), released they brake at LOIT_BRK_ACCEL and the position holds
where the vehicle stopped; the throttle stick is a climb rate (PILOT_SPEED_UP/DN, THR_DZ), the yaw
stick a yaw rate. The target goes through the input shaper like every target, so the canister swings
little. No pilot: it holds.

The vehicle boots in LOITER; armable, needs a position."""
from __future__ import annotations

from autopilot.modes.base import PilotMode
from autopilot.pilot import horizontal_velocity


def pilot_speeds(v, accel: float) -> tuple:
    """The shaper's limits under a pilot: LOIT_SPEED, PILOT_SPEED_UP, PILOT_SPEED_DN (0: _UP), the
    horizontal ``accel`` (m/s^2), PILOT_ACCEL_Z."""
    si = v.params.si
    return (si("LOIT_SPEED"), si("PILOT_SPEED_UP"), si("PILOT_SPEED_DN") or si("PILOT_SPEED_UP"), accel,
            si("PILOT_ACCEL_Z"))


def stopped(v) -> bool:
    """The target has stopped (its velocity is exactly 0 once the shaper has braked)."""
    return all(abs(float(x)) < 1e-9 for x in v.shaper.vel)


class Loiter(PilotMode):
    number = 5
    name = "LOITER"
    allows_arming = True
    summary = "holds position and altitude; the sticks fly a velocity (LOIT_SPEED), released it brakes and holds"

    def fly(self, v, d) -> None:
        si = v.params.si
        if d.still:
            if v.flight.target == "pilot":
                if stopped(v):
                    v.hold_here()
                else:
                    v.fly_pilot(speeds=pilot_speeds(v, si("LOIT_BRK_ACCEL")))
            return
        vel = horizontal_velocity(d, float(v.estimate.euler[2]), si("LOIT_SPEED"))
        accel = si("LOIT_ACC_MAX") if d.horizontal else si("LOIT_BRK_ACCEL")
        v.fly_pilot(vel_xy=vel, climb=d.climb, yaw_rate=d.yaw_rate, speeds=pilot_speeds(v, accel))
