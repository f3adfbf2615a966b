"""SMART_RTL (21): return home along the path flown since arming (:mod:`autopilot.srtl`), as
ArduCopter's ``mode_smart_rtl.cpp``: each point of the path in reverse at WPNAV_SPEED (passing through
the points without stopping), the last one (where it armed) 2 m higher, then the landing there
(LAND_SPEED ...). Refused without a path, with the reason (``SRTL_POINTS`` 0, deactivated when the path
filled up, not armed); a failsafe asking for it then flies its fallback ("SmartRTL Unavailable, Trying
RTL Mode"). Leaving it keeps what was not flown for the next time. Not armable, needs a position."""
from __future__ import annotations

import math

from autopilot.flight import RTL_TARGET_TOL, Phase
from autopilot.modes.base import FlightMode

PRELAND_RISE = 2.0         # m, the path's last point is flown this much higher (ArduCopter's pre-land position)


class SmartRtl(FlightMode):
    number = 21
    name = "SMART_RTL"
    is_autopilot = True
    stepping = True
    summary = "retraces the path flown since arming (SRTL_POINTS, SRTL_ACCURACY), then lands where it armed"

    def __init__(self):
        self.route: list = []

    def enter(self, v):
        r = super().enter(v)
        if not r.ok:
            return r
        path = v.smart_rtl
        if not path.active:
            return self.refusal(path.why)
        return r

    def start(self, v, previous) -> None:
        self.route = v.smart_rtl.take()
        if v.landed and v.flight.phase == Phase.IDLE:
            return
        v.hold_here(Phase.FLY)
        v.flight.target = "smart_rtl"
        self._next(v)

    def _goal(self):
        x, y, z = self.route[0]
        return (x, y, z + PRELAND_RISE) if len(self.route) == 1 else (x, y, z)

    def _next(self, v) -> None:
        if self.route:
            v.shaper.set_goal(self._goal())
        else:
            v.begin_land()

    def step(self, v) -> None:
        f = v.flight
        if f.target != "smart_rtl" or f.phase != Phase.FLY or not self.route:
            return
        sh = v.shaper
        goal = self._goal()
        if len(self.route) == 1:       # where it armed: arrive and stop, then land
            reached = sh.at_goal(RTL_TARGET_TOL) and math.dist(v.estimate.pos, goal) <= v.params.si("WPNAV_RADIUS")
        else:                          # on the way: on to the next point before slowing down
            a = v.params.si("WPNAV_ACCEL")
            speed2 = sum(float(x) ** 2 for x in sh.vel)
            reached = math.dist(sh.pos, goal) <= max(RTL_TARGET_TOL, speed2 / (2.0 * a) + 0.5)
        if reached:
            self.route.pop(0)
            self._next(v)

    def exit(self, v, following) -> None:
        if self.route:
            v.smart_rtl.give_back(self.route)
        self.route = []
