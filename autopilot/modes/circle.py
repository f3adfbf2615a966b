"""CIRCLE (7): circle a centre, as ArduCopter's ``mode_circle.cpp`` / ``AC_Circle``: the centre is
CIRCLE_RADIUS ahead of the nose where CIRCLE starts (the vehicle is on the circle), the turn at
CIRCLE_RATE (deg/s, positive clockwise), its speed limited to WPNAV_SPEED and its centripetal
acceleration to WPNAV_ACCEL, ramped up from rest; the nose points at the centre. A pilot's throttle
climbs or descends (PILOT_SPEED_UP/DN); with CIRCLE_OPTIONS bit 0 (ArduCopter's default) the sticks
steer the circle as ArduCopter's ``ModeCircle::run``: the pitch stick forward shrinks the radius, back
widens it, at WPNAV_SPEED at full stick (never below 0), the roll stick changes the rate by up to
1 deg/s per second, within 0..90 deg/s in the direction it turns (from 0, in the stick's direction).
CIRCLE_RADIUS 0 turns on the spot. Not armable, needs a position; on the ground it waits."""
from __future__ import annotations

import math

from autopilot.flight import Phase
from autopilot.modes.base import FlightMode
from physics.geometry import wrap_pi

ANGULAR_ACCEL_MIN = math.radians(2.0)     # rad/s^2, AC_CIRCLE_ANGULAR_ACCEL_MIN
RATE_MAX_DEG = 90.0                       # deg/s, the pilot's rate limit (ModeCircle::run)
OPTION_MANUAL = 1                         # CIRCLE_OPTIONS bit 0: the sticks steer the circle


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
        self.radius = 0.0         # m, CIRCLE_RADIUS at the start, then the pilot's
        self.rate_deg = 0.0       # deg/s clockwise, CIRCLE_RATE at the start, then the pilot's
        self._changing = False    # the roll stick is changing the rate (ArduCopter's speed_changing)

    def start(self, v, previous) -> None:
        self.rate = 0.0
        if v.landed and v.flight.phase == Phase.IDLE:
            self.centre = None
            return
        self._begin(v)

    def _begin(self, v) -> None:
        v.hold_here(Phase.FLY)
        psi = float(v.estimate.euler[2])
        r = self.radius = v.params.si("CIRCLE_RADIUS")
        self.rate_deg, self._changing = float(v.params["CIRCLE_RATE"]), False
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
        if v.pilot is not None and int(p["CIRCLE_OPTIONS"]) & OPTION_MANUAL:
            self._steer(v.pilot, p.si("WPNAV_SPEED"), dt)
        r = self.radius
        want = -math.radians(self.rate_deg)             # clockwise positive -> ENU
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

    def _steer(self, d, speed: float, dt: float) -> None:
        """The pilot's sticks ``d`` change the radius (pitch) and the rate (roll) this tick."""
        self.radius = max(self.radius - d.forward * speed * dt, 0.0)
        if d.right == 0.0:
            self._changing = False
            return
        change = d.right * dt
        if self.rate_deg > 0.0:
            self.rate_deg = min(max(self.rate_deg + change, 0.0), RATE_MAX_DEG)
        elif self.rate_deg < 0.0:
            self.rate_deg = min(max(self.rate_deg + change, -RATE_MAX_DEG), 0.0)
        elif not self._changing:
            self.rate_deg = change
        self._changing = True

    def exit(self, v, following) -> None:
        if v.flight.target == "circle":
            v.shaper.set_goal(v.shaper.pos)
