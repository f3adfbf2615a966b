"""The fixed-rate loop: sensors -> controller -> motor voltages held over ``physics_hz/control_hz``
plant steps (zero-order hold). Sim time only; no wall clock.

    h = Harness(plant, controller, sensors, physics_hz=1000, control_hz=500)
    h.reset(state)                      # default: plant.trim_hover()
    h.tick(Setpoint(pos=np.array([0, 0, 2.0])))
    rec = h.run(lambda t: setpoint, duration=10.0)   # dict of numpy arrays
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from autopilot.control.base import ControlOutput, Estimate, Setpoint


class RateError(ValueError):
    """The control rate is not an integer divisor of the physics rate (or is not positive)."""


def check_rates(physics_hz: float, control_hz: float) -> int:
    """The number of physics steps per control tick, or :class:`RateError`."""
    if not (physics_hz > 0 and control_hz > 0):
        raise RateError(f"rates must be positive (physics {physics_hz} Hz, control {control_hz} Hz)")
    ratio = physics_hz / control_hz
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9:
        raise RateError(f"control rate {control_hz:g} Hz must be an integer divisor of the physics rate "
                        f"{physics_hz:g} Hz (ratio {ratio:g}); e.g. {physics_hz / max(n, 1):g} Hz")
    return n


RECORD_FIELDS = ("t", "pos", "vel", "euler", "omega", "volts", "U", "attitude_d", "pos_d",
                 "load_pos", "cable_angle", "tension", "vbus", "taut")


class Harness:
    def __init__(self, plant, controller, sensors, physics_hz: float = 1000.0, control_hz: float = 500.0,
                 state=None):
        self.n = check_rates(physics_hz, control_hz)
        if abs(plant.dt - 1.0 / physics_hz) > 1e-12:
            raise RateError(f"physics_hz {physics_hz:g} disagrees with the plant step {plant.dt:g} s "
                            f"(PlantParams integration.dt)")
        self.plant, self.controller, self.sensors = plant, controller, sensors
        self.physics_hz, self.control_hz = float(physics_hz), float(control_hz)
        self.dt = 1.0 / control_hz
        self._state = None
        self._out: ControlOutput | None = None
        self._est: Estimate | None = None
        self._volts = np.zeros(4)
        self.reset(state)

    def reset(self, state=None) -> None:
        """Start from ``state`` (default: calm-air hover trim at 2 m) with a bumpless controller start."""
        if state is None:
            state, v = self.plant.trim_hover()
            self._volts = v
        self._state = state
        self.sensors.reset()
        self._est = self.sensors.measure(state, self._volts)
        self.controller.reset(self._est)
        self._out = None
        self._k = 0

    # ---- properties ----------------------------------------------------------------------------
    @property
    def state(self):
        return self._state

    @property
    def t(self) -> float:
        return self._state.t

    @property
    def last_output(self) -> ControlOutput | None:
        return self._out

    @property
    def estimate(self) -> Estimate | None:
        return self._est

    # ---- loop ----------------------------------------------------------------------------------
    def tick(self, setpoint: Setpoint) -> None:
        """One control period: measure, control, then ``n`` plant steps holding the voltages."""
        est = self.sensors.measure(self._state, self._volts)
        out = self.controller.update(est, setpoint, self.dt)
        self._est, self._out, self._volts = est, out, out.voltages
        self._state = self.plant.steps(self._state, out.voltages, self.n)
        self._k += 1

    def run(self, setpoint_fn: Callable[[float], Setpoint], duration: float, record: bool | int = True,
            on_tick: Callable | None = None, stop: Callable | None = None) -> dict[str, np.ndarray]:
        """Tick for ``duration`` s of sim time. ``setpoint_fn(t)`` gives the set-point; ``record``
        True (every tick), an int k (every k-th tick) or False. ``on_tick(harness)`` is called after
        each tick (e.g. to change the environment or switch controllers); ``stop(harness)`` True ends
        early. Returns arrays (see :data:`RECORD_FIELDS`); ``load_pos`` etc. are plant truth.
        The plant's derived outputs (cable angle, tension, vbus) are sampled at the recorded ticks."""
        every = int(record) if not isinstance(record, bool) else (1 if record else 0)
        n = int(round(duration * self.control_hz))
        rows: dict[str, list] = {k: [] for k in RECORD_FIELDS}
        p = self.plant.params
        for k in range(n):
            sp = setpoint_fn(self.t)
            if every and k % every == 0:
                self._record(rows, sp, p)
            self.tick(sp)
            if on_tick is not None:
                on_tick(self)
            if stop is not None and stop(self):
                break
        if every:
            self._record(rows, setpoint_fn(self.t), p)
        return {k: np.array(v) for k, v in rows.items()}

    def _record(self, rows, sp: Setpoint, p) -> None:
        s = self._state
        out = self._out
        rows["t"].append(s.t)
        rows["pos"].append(s.pos)
        rows["vel"].append(s.vel)
        rows["euler"].append(s.euler)
        rows["omega"].append(s.omega)
        rows["volts"].append(self._volts.copy() if out is not None else self._volts)
        rows["U"].append(out.U if out is not None else np.full(4, np.nan))
        rows["attitude_d"].append(out.attitude_d if out is not None else np.full(3, np.nan))
        rows["pos_d"].append(np.asarray(sp.pos, dtype=float) if sp.pos is not None else np.full(3, np.nan))
        lp = s.load_pos
        rows["load_pos"].append(lp)
        # cable angle from geometry (cheap); tension and vbus from the plant outputs (40 us)
        o = self.plant.outputs(s, self._volts)
        rows["cable_angle"].append(o.cable_angle)
        rows["tension"].append(o.tension)
        rows["vbus"].append(o.battery_voltage)
        rows["taut"].append(float(s.taut))
