"""Speed of the controllers and the control loop (``slung-sitl bench --only controller``; docs/performance.md).

``controller_steps_per_s[_pid,_adrc]``: step-kernel calls per wall second on a hover, through the
controller table's dispatcher as the loop's kernel calls it (the plain key is the vehicle's default
controller, PD-ADRC); ``controller_us_*`` the same as µs per call; ``harness_rtf_*``: simulated seconds
per wall second of :class:`autopilot.loop.ControlLoop` (plant 1 kHz + ideal sensors + controller 500 Hz,
one tick per call with a given set-point). Numba kernels are run once before timing.
"""
from __future__ import annotations

import time

import numpy as np

from autopilot.control import CascadePID, PDADRC, Sensors, Setpoint, table
from autopilot.layout import OUT, SP
from autopilot.loop import ControlLoop
from physics import Plant, PlantParams


def measure(controller=None, seconds: float = 2.0) -> dict[str, float]:
    """Controller steps per second of wall time on a hover (``controller_steps_per_s``: the step
    kernel through the table's dispatcher, called from Python as the loop's kernel calls it, on the
    loop's estimate) and the loop's real-time factor (plant 1 kHz + ideal sensors + controller 500 Hz,
    one tick per call with a given set-point)."""
    res = {}
    for ctrl in ([controller] if controller is not None else [CascadePID(), PDADRC()]):
        plant = Plant(PlantParams.from_seed())
        h = ControlLoop(plant, ctrl, Sensors(plant))
        sp = Setpoint(pos=np.array([0.0, 0.0, 2.0]))
        h.tick(sp)                                    # (prepares the controller for the period)
        est = h.estimate.vector()
        spv = np.zeros(SP.SIZE)
        flags = sp.pack(spv)
        out = np.zeros(OUT.SIZE)
        kind, S, G, dt = table.type_of(ctrl), ctrl.S, ctrl.G, h.dt
        step = table.step
        n = 5000
        t0 = time.perf_counter()
        for _ in range(n):
            step(kind, S, G, est, spv, flags, dt, out)
        wall = time.perf_counter() - t0
        res[f"{ctrl.name}.controller_steps_per_s"] = n / wall
        res[f"{ctrl.name}.controller_us"] = wall / n * 1e6
        h.reset()
        t0 = time.perf_counter()
        h.run(lambda t: sp, seconds, record=False)
        res[f"{ctrl.name}.harness_realtime_factor"] = seconds / (time.perf_counter() - t0)
    return res


def bench_controller(quick: bool = False) -> dict[str, float]:
    """``slung-sitl bench --only controller``: controller steps per second (hover, both
    controllers) and the loop's real-time factor (plant 1 kHz + ideal sensors + controller 500 Hz).
    ``controller_steps_per_s`` is the vehicle's default controller (PD-ADRC). Numba kernels are run
    once before timing."""
    seconds = 1.0 if quick else 4.0
    out: dict[str, float] = {}
    for ctrl in (CascadePID(), PDADRC()):
        measure(ctrl, 0.05)                      # warm-up: numba cache loads
        r = measure(ctrl, seconds)
        k = ctrl.name.lower()
        out[f"controller_steps_per_s_{k}"] = round(r[f"{ctrl.name}.controller_steps_per_s"])
        out[f"controller_us_{k}"] = round(r[f"{ctrl.name}.controller_us"], 2)
        out[f"harness_rtf_{k}"] = round(r[f"{ctrl.name}.harness_realtime_factor"], 1)
    out["controller_steps_per_s"] = out["controller_steps_per_s_adrc"]
    return out
