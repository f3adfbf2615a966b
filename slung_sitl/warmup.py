"""``slung-sitl warmup``: compile (or load from cache) every numba kernel once.

numba compiles a kernel at its first call and caches it (``physics.jit``); the first flight after an
install would otherwise stall for several seconds mid-air while that happens. ``make`` runs this once
after installing, so `make run` and `make test` start with warm caches.
"""
from __future__ import annotations

import tempfile
import time
import warnings

import numpy as np

from autopilot.control import Setpoint, table
from autopilot.layout import OUT, SP
from autopilot.modes import Mode
from autopilot.onboard_log import OnboardLog
from autopilot.sitl import build_vehicle
from gcs_bridge.dataflash.writer import DataflashLog
from physics import Environment, Noise, Plant


def configure(p) -> None:
    p.add_argument("--quiet", action="store_true")


def warm_up() -> float:
    """Fly a short GUIDED hop with each controller (the control loop's kernel with the plant, sensors,
    controllers, shaper and the resets; the first with its onboard log, in a temporary directory: the
    log's row and packing kernels), a controller switch, one controller step called from Python
    (the bench's), and the plant's per-step path with angular-acceleration noise. numba's note that
    the controller table's dispatch uses an experimental feature (printed while compiling) is muted."""

    t0 = time.perf_counter()
    with warnings.catch_warnings(), tempfile.TemporaryDirectory(prefix="slung-sitl-warmup-") as tmp:
        warnings.filterwarnings("ignore", message="First-class function type feature is experimental")
        for ctrl in ("adrc", "pid"):
            v = build_vehicle(controller=ctrl)
            sink = DataflashLog(tmp) if ctrl == "adrc" else None
            if sink is not None:
                v.onboard_log = OnboardLog(v, sink)
            v.advance(0.6)
            v.set_mode(Mode.GUIDED)
            v.arm()
            v.takeoff(1.0)
            v.advance(1.0)
            v.params.set("CTRL_TYPE", 1 if ctrl == "pid" else 0, persist=False)
            v.advance(0.1)
            v.telemetry()
            c = v.loop.controller.current
            sp = np.zeros(SP.SIZE)
            table.step(table.type_of(c), c.S, c.G, v.loop.estimate.vector(), sp,
                       Setpoint(pos=np.zeros(3)).pack(sp), v.loop.dt, np.zeros(OUT.SIZE))
            if sink is not None:
                v.onboard_log.close()
                sink.shutdown()
        plant = Plant(environment=Environment(noise=Noise(0.005, 0.1)))   # the per-step path (noise)
        s, volts = plant.trim_hover()
        plant.steps(s, volts, 2)
        plant.outputs(s, volts)
    return time.perf_counter() - t0


def run(args) -> int:
    dt = warm_up()
    if not args.quiet:
        print(f"slung-sitl: numerical kernels ready ({dt:.1f} s)")
    return 0
