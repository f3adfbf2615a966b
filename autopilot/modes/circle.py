"""CIRCLE (7): circle a centre, as ArduCopter's ``mode_circle.cpp`` / ``AC_Circle``: the centre is
CIRCLE_RADIUS ahead of the nose where CIRCLE starts (the vehicle is on the circle), the turn at
CIRCLE_RATE (deg/s, positive clockwise), its speed limited to WPNAV_SPEED and its centripetal
acceleration to WPNAV_ACCEL, ramped up from rest; the nose points at the centre. A pilot's throttle
climbs or descends (PILOT_SPEED_UP/DN), as ArduCopter's manual control of the circle. CIRCLE_RADIUS 0
turns on the spot. Not armable, needs a position; on the ground it waits."""
from __future__ import annotations

import math

from autopilot.flight import Phase
from autopilot.modes.base import FlightMode
from physics.geometry import wrap_pi

ANGULAR_ACCEL_MIN = math.radians(2.0)     # rad/s^2, AC_CIRCLE_ANGULAR_ACCEL_MIN


class Circle(FlightMode):
    number = 7
    name = "CIRCLE"
    is_autopilot = True
    stepping = True
    summary = "circles a centre CIRCLE_RADIUS ahead at CIRCLE_RATE, nose to the centre; a pilot's throttle climbs"

    def __init__(self):
        self.centre = (0.0, 0.0)
        self.angle = 0.0          # rad ENU, of the target seen from the centre
        self.rate = 0.0           # rad/s ENU (anticlockwise positive), ramped

    def start(self, v, previous) -> None:
        self.rate = 0.0
        if v.landed and v.flight.phase == Phase.IDLE:
            self.centre = None
            return
        self._begin(v)

    def _begin(self, v) -> None:
        v.hold_here(Phase.FLY)
        psi = float(v.estimate.euler[2])
        r = v.params.si("CIRCLE_RADIUS")
        x, y = float(v.shaper.pos[0]), float(v.shaper.pos[1])
        self.centre = (x + r * math.cos(psi), y + r * math.sin(psi))
        self.angle = psi + math.pi
        f = v.flight
        f.target, f.yaw, f.yaw_rate = "circle", psi, None

    def step(self, v) -> None:
        f = v.flight
        if self.centre is None:
            if v.landed and f.phase == Phase.IDLE:
                return
            self._begin(v)
        if f.target != "circle":
            return
        p = v.params
        dt = v.nav_dt
        r = p.si("CIRCLE_RADIUS")
        want = -p.si("CIRCLE_RATE")                    # clockwise positive -> ENU
        if r > 0.0:
            vmax, amax = p.si("WPNAV_SPEED"), p.si("WPNAV_ACCEL")
            limit = min(vmax / r, math.sqrt(amax / r))
            want = max(-limit, min(limit, want))
            accel = max(abs(want), ANGULAR_ACCEL_MIN)
        else:
            accel = max(abs(want), ANGULAR_ACCEL_MIN)
        self.rate += max(-accel * dt, min(accel * dt, want - self.rate))
        self.angle += self.rate * dt
        climb = v.pilot.climb if v.pilot is not None else 0.0
        sh = v.shaper
        cx, cy = self.centre
        sh.pos[0], sh.pos[1] = cx + r * math.cos(self.angle), cy + r * math.sin(self.angle)
        w = self.rate
        sh.set_velocity((-r * w * math.sin(self.angle), r * w * math.cos(self.angle), climb))
        f.yaw = float(wrap_pi(self.angle + math.pi))   # the nose at the centre (on the spot: turning)

    def exit(self, v, following) -> None:
        if v.flight.target == "circle":
            v.shaper.set_goal(v.shaper.pos)
