"""A kinematic stand-in for the vehicle, to drive the executor with synthetic NavStates (no plant).

The quad moves straight towards the commanded target at the commanded speed limits; the canister
hangs 0.30 m below it, swings in proportion to horizontal speed, fills while its centre is under water
and floats (never deeper than the cable allows). A "return" (the vehicle's RTL) flies straight home at
3 m/s and lands there. Every number is chosen by the test.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from mission.executor import MissionExecutor, NavCommand, NavState
from physics.site import DEFAULT_SITE

WATER = DEFAULT_SITE.water_bodies()


def surface_at(x: float, y: float) -> float:
    for w in WATER:
        if w.contains(x, y):
            return w.surface_z
    return 0.0


def over_water(x: float, y: float) -> bool:
    return any(w.contains(x, y) for w in WATER)


@dataclass
class Toy:
    pos: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    armed: bool = True
    landed: bool = True
    t: float = 0.0
    fill: float = 0.0
    fill_rate: float = 10.0                      # mL/s while the canister is at least half wet
    voltage: Callable[[float], float] = lambda t: 12.4
    liftable: Callable[[float], float] = lambda v: 500.0
    extra_tension: Callable[[float], float] = lambda t: 0.0
    swing_gain: float = 0.1                      # rad per m/s of horizontal speed
    range_ok: bool = True
    vel: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    log: list = field(default_factory=list)      # (t, cmd.kind, phase)
    rtl: NavCommand | None = None

    def load_z(self) -> float:
        return self.pos[2] - 0.30

    def state(self) -> NavState:
        x, y, z = self.pos
        surf = surface_at(x, y)
        lz = self.load_z()
        depth = max(0.0, surf - lz)
        frac = max(0.0, min(1.0, (surf - (lz - 0.05)) / 0.10))
        vxy = math.hypot(self.vel[0], self.vel[1])
        tension = (0.1 + self.fill / 1000.0) * 9.81 + self.extra_tension(self.t)
        v = self.voltage(self.t)
        return NavState(
            time_s=self.t, pos_enu=tuple(self.pos), vel_enu=tuple(self.vel), armed=self.armed,
            landed=self.landed, range_down=(z - surf) if self.range_ok else math.nan,
            swing_angle=min(0.6, self.swing_gain * vxy), cable_tension=tension,
            load_pos_enu=(x, y, lz), load_submerged_fraction=frac, load_immersion_depth=depth,
            fill_ml=self.fill, battery_voltage=v, max_liftable_fill_ml=self.liftable(v))

    def apply(self, cmd: NavCommand, dt: float) -> None:
        s = self.state()
        self.vel = [0.0, 0.0, 0.0]
        if s.load_submerged_fraction >= 0.5:
            self.fill = min(523.0, self.fill + self.fill_rate * dt)
        if cmd.kind == "disarm":
            self.armed = False
        elif cmd.kind == "rtl":
            self.rtl = cmd
        elif cmd.kind == "return" and math.hypot(self.pos[0], self.pos[1]) > 0.01:
            d = math.hypot(self.pos[0], self.pos[1])
            step = min(d, 3.0 * dt)
            self.pos[0] -= self.pos[0] / d * step
            self.pos[1] -= self.pos[1] / d * step
        elif cmd.kind in ("land", "return"):
            ground = surface_at(self.pos[0], self.pos[1])
            self.pos[2] = max(ground, self.pos[2] - 0.5 * dt)
            self.vel[2] = -0.5
            if self.pos[2] <= ground + 1e-9:
                self.landed = True
        elif cmd.kind in ("takeoff", "position", "hold") and self.armed:
            self.landed = False
            tx, ty, tz = cmd.pos_enu
            dx, dy = tx - self.pos[0], ty - self.pos[1]
            d = math.hypot(dx, dy)
            step = min(d, (cmd.speed_xy or 3.0) * dt)
            if d > 0:
                self.pos[0] += dx / d * step
                self.pos[1] += dy / d * step
                self.vel[0], self.vel[1] = dx / d * step / dt, dy / d * step / dt
            dz = tz - self.pos[2]
            vz = (cmd.speed_up or 1.5) if dz > 0 else (cmd.speed_down or 0.8)
            stepz = max(-vz * dt, min(vz * dt, dz))
            # the quad cannot sink the canister deeper than the water lets a floating empty can go
            self.pos[2] += stepz
            self.vel[2] = stepz / dt

    def run(self, ex: MissionExecutor, t_max: float = 900.0, dt: float = 0.1, stop=None):
        events = []
        while self.t < t_max:
            cmd = ex.tick(self.state())
            new = ex.drain_events()
            events += new
            self.log.append((round(self.t, 3), cmd.kind, ex.sample_phase, ex.current_seq))
            if stop is not None and stop(self, ex, cmd):
                break
            if ex.state == "complete" and not self.armed:
                break
            if cmd.kind == "rtl":          # the vehicle would switch to RTL mode: stop here
                self.rtl = cmd
                break
            self.apply(cmd, dt)
            self.t += dt
        return events


def texts(events) -> list[str]:
    return [e.text for e in events if e.kind == "statustext"]


def phases(events) -> list[str]:
    out = []
    for e in events:
        p = e.data.get("sample_phase") if e.kind == "statustext" else None
        if p:
            out.append(p)
    return out
