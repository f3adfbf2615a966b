"""Speed of the controllers (``slung-sitl bench --only controller``; docs/performance.md).

``controller_steps_per_s[_pid,_adrc]``: ``controller.update`` calls per wall second on a hover
(the plain key is the vehicle's default controller, PD-ADRC); ``controller_us_*`` the same as µs per
call; ``harness_rtf_*``: simulated seconds per wall second of :class:`autopilot.harness.Harness`
(plant 1 kHz + ideal sensors + controller 500 Hz). Numba kernels are run once before timing.
"""
from __future__ import annotations

import time

import numpy as np

from autopilot.control import PDADRC, CascadePID, Sensors, Setpoint
from autopilot.harness import Harness
from physics import Plant, PlantParams


def measure(controller, seconds: float = 2.0) -> dict[str, float]:
    """``controller``'s updates per wall second on a hover (5000 calls) and the harness' real-time
    factor over ``seconds`` of sim time; keys prefixed with the controller's name."""
    plant = Plant(PlantParams.from_seed())
    h = Harness(plant, controller, Sensors(plant))
    sp = Setpoint(pos=np.array([0.0, 0.0, 2.0]))
    est = h.estimate
    n = 5000
    t0 = time.perf_counter()
    for _ in range(n):
        controller.update(est, sp, h.dt)
    dt = time.perf_counter() - t0
    res = {f"{controller.name}.controller_steps_per_s": n / dt,
           f"{controller.name}.controller_us": dt / n * 1e6}
    h.reset()
    t0 = time.perf_counter()
    h.run(lambda t: sp, seconds, record=False)
    res[f"{controller.name}.harness_realtime_factor"] = seconds / (time.perf_counter() - t0)
    return res


def bench_controller(quick: bool = False) -> dict[str, float]:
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
