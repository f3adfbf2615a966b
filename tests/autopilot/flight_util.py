"""Shared helpers of the flight tests (sim time only, seeded generators)."""
from __future__ import annotations

import numpy as np

from autopilot.control import SensorConfig, Sensors, Setpoint, make_controller
from autopilot.loop import ControlLoop
from physics import Environment, Noise, Plant, PlantParams

HOME = np.array([0.0, 0.0, 2.0])


def make(kind, env="calm", fill=0.0, sensors=None, seed=1, **overrides):
    plant = Plant(PlantParams.from_seed(), environment=env, rng=np.random.default_rng(seed))
    sens = Sensors(plant, sensors or SensorConfig.ideal(), rng=np.random.default_rng(seed + 100))
    h = ControlLoop(plant, make_controller(kind, **overrides), sens)
    s0, v0 = plant.trim_hover(tuple(HOME), fill_volume=fill)
    h.reset(s0, volts=v0)
    return h


def step_metrics(t, y, y0, y1, band=0.05):
    """(overshoot fraction, settling time into +-band of the step, final value)."""
    s = y1 - y0
    r = (y - y0) / s
    over = max(0.0, float(r.max()) - 1.0)
    outside = np.nonzero(np.abs(r - 1.0) > band)[0]
    ts = float(t[outside[-1] + 1] - t[0]) if len(outside) and outside[-1] + 1 < len(t) else (
        0.0 if not len(outside) else np.inf)
    return over, ts, float(y[-1])


def constant_torque_env(sigma=2.0):
    """An Environment whose angular-acceleration 'noise' is one held sample: a constant disturbance
    (rad/s^2, drawn from the plant's seeded generator) for the whole flight."""
    T = 1e4
    return Environment(noise=Noise(power=sigma ** 2 * T, sample_time=T))


__all__ = ["make", "step_metrics", "constant_torque_env", "HOME", "Setpoint"]
