"""Speed of the plant alone (``slung-sitl bench --only plant``; docs/performance.md).

``plant_rtf``: simulated seconds per wall second of ``Plant.steps`` at hover (1 kHz RK4 with the
hybrid cable events); ``plant_derivatives_per_s``: calls per wall second of the numba derivative
kernel alone. Both after a first call (numba cache loads excluded).
"""
from __future__ import annotations

import time

import numpy as np

from physics import Plant
from physics import kernel as K
from physics import layout as Lx


def bench_plant(quick: bool = False) -> dict:
    plant = Plant()
    state, volts = plant.trim_hover((0.0, 0.0, 5.0))
    plant.steps(state, volts, 10)
    n = 20000 if quick else 100000
    t0 = time.perf_counter()
    plant.steps(state, volts, n)
    wall = time.perf_counter() - t0
    rtf = n * plant.dt / wall
    x = state.as_array()
    dx = np.zeros(Lx.X.SIZE)
    aux = np.zeros(Lx.AUX.SIZE)
    args = (plant._p, plant._env, plant._wpoly, plant._wstart, plant._wsurf, plant._wbot, np.zeros(3), dx, aux)
    K.derivatives(0.0, x, volts, *args)
    m = 50000 if quick else 200000
    t0 = time.perf_counter()
    _loop_derivs(K.derivatives, x, volts, args, m)
    dps = m / (time.perf_counter() - t0)
    return {"plant_rtf": round(rtf, 1), "plant_derivatives_per_s": round(dps)}


def _loop_derivs(fn, x, volts, args, m):
    for _ in range(m):
        fn(0.0, x, volts, *args)
