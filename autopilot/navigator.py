"""Target shaping: a kinematic position target that moves towards a goal with speed and
acceleration limits (the role of ArduCopter's WPNAV/position-control shaping).

The controller tracks ``pos`` with ``vel`` as feed-forward, so legs start and stop smoothly and the
slung canister is not jerked into a large swing. Pure; time is the ``dt`` passed in. The update runs
at the control rate inside the control loop's kernel (:mod:`autopilot.loop`), so it is a small numba
function (:func:`shaper_step`) over one flat vector (layout ``SH`` of :mod:`autopilot.layout`).
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from autopilot.layout import SH
from physics.jit import kernel


@kernel
def shaper_step(s, dt, v_xy, v_up, v_dn, a_xy, a_z):
    """Advance the shaper ``s`` (layout SH) by ``dt`` s towards its goal (MODE 0) or velocity goal
    (MODE 1) within the speed limits ``v_xy``, ``v_up``, ``v_dn`` (m/s) and accelerations ``a_xy``,
    ``a_z`` (m/s^2)."""
    des0 = 0.0
    des1 = 0.0
    des2 = 0.0
    if s[SH.MODE] > 0.5:
        des0 = s[SH.VGOAL]
        des1 = s[SH.VGOAL + 1]
        des2 = s[SH.VGOAL + 2]
        hx = math.sqrt(des0 * des0 + des1 * des1)
        if hx > v_xy > 0:
            des0 *= v_xy / hx
            des1 *= v_xy / hx
        des2 = min(max(des2, -v_dn), v_up)
    else:
        ex = s[SH.GOAL] - s[SH.POS]
        ey = s[SH.GOAL + 1] - s[SH.POS + 1]
        ez = s[SH.GOAL + 2] - s[SH.POS + 2]
        dh = math.sqrt(ex * ex + ey * ey)
        tdt = max(dt, 1e-6)
        # speed that still allows stopping at the goal: sqrt(2 a d), capped; linear near the goal
        sh = min(v_xy, math.sqrt(2.0 * a_xy * dh), 2.0 * dh / tdt * 0.5)
        if dh > 1e-9:
            des0 = sh * ex / dh
            des1 = sh * ey / dh
        dz = abs(ez)
        sz = min(v_up if ez > 0 else v_dn, math.sqrt(2.0 * a_z * dz), dz / tdt * 0.5)
        if dz > 1e-9:
            des2 = sz if ez >= 0 else -sz
    # acceleration limits
    dvx = des0 - s[SH.VEL]
    dvy = des1 - s[SH.VEL + 1]
    dvh = math.sqrt(dvx * dvx + dvy * dvy)
    lim = a_xy * dt
    if dvh > lim:
        dvx *= lim / dvh
        dvy *= lim / dvh
    dvz = min(max(des2 - s[SH.VEL + 2], -a_z * dt), a_z * dt)
    s[SH.VEL] += dvx
    s[SH.VEL + 1] += dvy
    s[SH.VEL + 2] += dvz
    for i in range(3):
        s[SH.POS + i] += s[SH.VEL + i] * dt
    if s[SH.MODE] < 0.5:
        # snap when within one step of the goal (no limit cycle around it)
        d2 = 0.0
        for i in range(3):
            d2 += (s[SH.POS + i] - s[SH.GOAL + i]) ** 2
        v2 = s[SH.VEL] ** 2 + s[SH.VEL + 1] ** 2 + s[SH.VEL + 2] ** 2
        if math.sqrt(d2) < 1e-3 and math.sqrt(v2) < a_xy * dt * 2:
            for i in range(3):
                s[SH.POS + i] = s[SH.GOAL + i]
                s[SH.VEL + i] = 0.0


class TargetShaper:
    """``pos``, ``vel`` and ``goal`` are length-3 views into the shaper's ``vector`` (layout SH;
    assignable by item); the control loop advances it."""

    def __init__(self, pos=(0.0, 0.0, 0.0)):
        self.vector = np.zeros(SH.SIZE)
        self.vector[SH.POS:SH.POS + 3] = pos
        self.vector[SH.GOAL:SH.GOAL + 3] = pos

    # views (item assignment writes through); assigning a whole sequence copies into the view
    @property
    def pos(self):
        return self.vector[SH.POS:SH.POS + 3]

    @pos.setter
    def pos(self, v):
        self.vector[SH.POS:SH.POS + 3] = v

    @property
    def vel(self):
        return self.vector[SH.VEL:SH.VEL + 3]

    @vel.setter
    def vel(self, v):
        self.vector[SH.VEL:SH.VEL + 3] = v

    @property
    def goal(self):
        return self.vector[SH.GOAL:SH.GOAL + 3]

    @property
    def vel_goal(self):
        return self.vector[SH.VGOAL:SH.VGOAL + 3].copy() if self.vector[SH.MODE] > 0.5 else None

    def reset(self, pos, vel=(0.0, 0.0, 0.0)) -> None:
        self.vector[SH.POS:SH.POS + 3] = pos
        self.vector[SH.VEL:SH.VEL + 3] = vel
        self.vector[SH.GOAL:SH.GOAL + 3] = pos
        self.vector[SH.MODE] = 0.0

    def set_goal(self, goal) -> None:
        self.vector[SH.GOAL:SH.GOAL + 3] = [float(v) for v in goal]
        self.vector[SH.MODE] = 0.0

    def set_velocity(self, vel) -> None:
        self.vector[SH.VGOAL:SH.VGOAL + 3] = [float(v) for v in vel]
        self.vector[SH.MODE] = 1.0

    def at_goal(self, tol: float = 0.05) -> bool:
        s = self.vector
        return (s[SH.MODE] < 0.5 and math.dist(s[SH.POS:SH.POS + 3], s[SH.GOAL:SH.GOAL + 3]) < tol
                and math.hypot(s[SH.VEL], s[SH.VEL + 1], s[SH.VEL + 2]) < 0.05)

    def update(self, dt: float, v_xy: float, v_up: float, v_dn: float, a_xy: float, a_z: float = 2.0) -> None:
        shaper_step(self.vector, float(dt), float(v_xy), float(v_up), float(v_dn), float(a_xy), float(a_z))
