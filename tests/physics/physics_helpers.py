"""Shared helpers for the physics tests."""
import math

import numpy as np
from scipy.optimize import brentq

from physics import Plant, PlantParams, State

# Plant with every dissipative / external term off: the conservative rigid-body-plus-rod system.
NO_DRAG = {"air": {"quad_drag": 0.0, "load_cd": 0.0}}


def no_drag_params(**extra) -> PlantParams:
    data = {k: dict(v) for k, v in NO_DRAG.items()}
    for sec, body in extra.items():
        data.setdefault(sec, {}).update(body)
    return PlantParams.from_dict(data)


def raw_tension(plant: Plant, state: State, volts=np.zeros(4)) -> float:
    """The tension the kernel computes at ``state`` (not clamped at zero like ``Outputs.tension``)."""
    from physics import layout as Lx

    plant.derivatives(state.t, state, volts)
    return float(plant._aux[Lx.AUX.TENSION])


def aux(plant: Plant, state: State, volts=np.zeros(4)) -> np.ndarray:
    plant.derivatives(state.t, state, volts)
    return plant._aux.copy()


def cap_volume(h, r):
    """Spherical cap volume (m^3) of height h (m) of a sphere of radius r (independent of the kernel's)."""
    return math.pi * h * h * (3 * r - h) / 3


def draft_for(mass, rho, r):
    """Archimedes: the cap height (m) whose displaced water weighs ``mass`` (kg)."""
    return brentq(lambda h: cap_volume(h, r) - mass / rho, 0.0, 2 * r, xtol=1e-15)


def period(plant: Plant, state: State, signal, n_steps: int, volts=np.zeros(4)):
    """Mean period (s) of ``signal(state)`` (oscillating about 0) over ``n_steps`` plant steps, from
    upward zero crossings (linear interpolation). Returns (period, last state)."""
    ts, ys = np.empty(n_steps), np.empty(n_steps)
    s = state
    for k in range(n_steps):
        s = plant.step(s, volts)
        ts[k], ys[k] = s.t, signal(s)
    i = np.where((ys[:-1] < 0) & (ys[1:] >= 0))[0]
    assert len(i) >= 3, f"only {len(i)} upward zero crossings"
    tc = ts[i] - ys[i] * (ts[i + 1] - ts[i]) / (ys[i + 1] - ys[i])
    return float(np.mean(np.diff(tc))), s
