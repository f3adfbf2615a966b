"""Target shaping: a kinematic position target that moves towards a goal with speed and
acceleration limits (the role of ArduCopter's WPNAV/position-control shaping).

The controller tracks ``pos`` with ``vel`` as feed-forward, so legs start and stop smoothly and the
slung canister is not jerked into a large swing. Pure; time is the ``dt`` passed in.
"""
from __future__ import annotations

import math


class TargetShaper:
    def __init__(self, pos=(0.0, 0.0, 0.0)):
        self.pos = [float(v) for v in pos]
        self.vel = [0.0, 0.0, 0.0]
        self.goal = list(self.pos)
        self.vel_goal: list[float] | None = None  # velocity mode (GUIDED velocity targets)

    def reset(self, pos, vel=(0.0, 0.0, 0.0)) -> None:
        self.pos = [float(v) for v in pos]
        self.vel = [float(v) for v in vel]
        self.goal = list(self.pos)
        self.vel_goal = None

    def set_goal(self, goal) -> None:
        self.goal = [float(v) for v in goal]
        self.vel_goal = None

    def set_velocity(self, vel) -> None:
        self.vel_goal = [float(v) for v in vel]

    def at_goal(self, tol: float = 0.05) -> bool:
        return self.vel_goal is None and math.dist(self.pos, self.goal) < tol and math.hypot(*self.vel) < 0.05

    def update(self, dt: float, v_xy: float, v_up: float, v_dn: float, a_xy: float, a_z: float = 2.0) -> None:
        if self.vel_goal is not None:
            des = list(self.vel_goal)
            hx = math.hypot(des[0], des[1])
            if hx > v_xy > 0:
                des[0] *= v_xy / hx
                des[1] *= v_xy / hx
            des[2] = min(max(des[2], -v_dn), v_up)
        else:
            ex, ey, ez = (self.goal[i] - self.pos[i] for i in range(3))
            dh = math.hypot(ex, ey)
            # speed that still allows stopping at the goal: sqrt(2 a d), capped; linear near the goal
            sh = min(v_xy, math.sqrt(2.0 * a_xy * dh), 2.0 * dh / max(dt, 1e-6) * 0.5)
            des = [sh * ex / dh, sh * ey / dh, 0.0] if dh > 1e-9 else [0.0, 0.0, 0.0]
            dz = abs(ez)
            sz = min(v_up if ez > 0 else v_dn, math.sqrt(2.0 * a_z * dz), dz / max(dt, 1e-6) * 0.5)
            des[2] = math.copysign(sz, ez) if dz > 1e-9 else 0.0
        # acceleration limits
        dvx, dvy = des[0] - self.vel[0], des[1] - self.vel[1]
        dvh = math.hypot(dvx, dvy)
        lim = a_xy * dt
        if dvh > lim:
            dvx *= lim / dvh
            dvy *= lim / dvh
        dvz = min(max(des[2] - self.vel[2], -a_z * dt), a_z * dt)
        self.vel[0] += dvx
        self.vel[1] += dvy
        self.vel[2] += dvz
        for i in range(3):
            self.pos[i] += self.vel[i] * dt
        if self.vel_goal is None:
            # snap when within one step of the goal (no limit cycle around it)
            if math.dist(self.pos, self.goal) < 1e-3 and math.hypot(*self.vel) < a_xy * dt * 2:
                self.pos = list(self.goal)
                self.vel = [0.0, 0.0, 0.0]
