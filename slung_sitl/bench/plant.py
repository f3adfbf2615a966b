"""Speed of the plant alone (``slung-sitl bench --only plant``; docs/performance.md).

``plant_rtf``: simulated seconds per wall second of ``Plant.steps`` at hover (1 kHz RK4 with the hybrid
cable events) for the emulator's plant (the default configuration's: the realistic terms on);
``plant_rtf_seed``: the same for the seed's model (``PlantParams.from_seed()``);
``plant_derivatives_per_s``: calls per wall second of the numba derivative kernel alone (emulator's
plant). All after a first call (numba cache loads excluded).
"""
from __future__ import annotations

import time

import numpy as np

from autopilot.config import load as load_config
from physics import Plant, PlantParams
from physics.dynamics import derivatives
from physics import layout as Lx


def _plant_rtf(plant: Plant, n: int) -> float:
    state, volts = plant.trim_hover((0.0, 0.0, 5.0))
    plant.steps(state, volts, 10)
    t0 = time.perf_counter()
    plant.steps(state, volts, n)
    return n * plant.dt / (time.perf_counter() - t0)


def bench_plant(quick: bool = False) -> dict:
    n = 20000 if quick else 100000
    plant = Plant(load_config().plant)
    rtf = _plant_rtf(plant, n)
    rtf_seed = _plant_rtf(Plant(PlantParams.from_seed()), n)
    state, volts = plant.trim_hover((0.0, 0.0, 5.0))
    x = state.as_array()
    args = (*plant.kernel_vectors, np.zeros(3), np.zeros(Lx.X.SIZE), np.zeros(Lx.AUX.SIZE))
    derivatives(0.0, x, volts, *args)
    m = 50000 if quick else 200000
    t0 = time.perf_counter()
    _loop_derivs(derivatives, x, volts, args, m)
    dps = m / (time.perf_counter() - t0)
    return {"plant_rtf": round(rtf, 1), "plant_rtf_seed": round(rtf_seed, 1), "plant_derivatives_per_s": round(dps)}


def _loop_derivs(fn, x, volts, args, m):
    for _ in range(m):
        fn(0.0, x, volts, *args)
