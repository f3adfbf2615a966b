"""``slung-sitl bench [--json] [--only NAME ...]``: the speed figures of docs/performance.md.

Each figure is measured in this process on this machine (numba compile time excluded: every kernel is
run once before timing). The JSON object has one key per figure.
"""
from __future__ import annotations

import json
import sys
import time


def configure(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--only", action="append", metavar="NAME",
                   help="measure only these figures (plant, controller, stack, demo, experiments)")
    p.add_argument("--quick", action="store_true", help="shorter runs (less precise)")


def _plant_rtf(plant, n: int) -> float:
    state, volts = plant.trim_hover((0.0, 0.0, 5.0))
    plant.steps(state, volts, 10)
    t0 = time.perf_counter()
    plant.steps(state, volts, n)
    return n * plant.dt / (time.perf_counter() - t0)


def bench_plant(quick: bool = False) -> dict:
    """``plant_rtf``: the emulator's plant (the default configuration's, realistic terms on) at hover;
    ``plant_rtf_seed``: the seed's model (PlantParams.from_seed())."""
    import numpy as np

    from autopilot.config import load as load_config
    from physics import Plant, PlantParams

    n = 20000 if quick else 100000
    plant = Plant(load_config().plant)
    rtf = _plant_rtf(plant, n)
    rtf_seed = _plant_rtf(Plant(PlantParams.from_seed()), n)
    state, volts = plant.trim_hover((0.0, 0.0, 5.0))
    from physics import kernel as K, layout as Lx

    x = state.as_array()
    dx = np.zeros(Lx.X.SIZE)
    aux = np.zeros(Lx.AUX.SIZE)
    args = (plant._p, plant._env, plant._wpoly, plant._wstart, plant._wsurf, plant._wbot, np.zeros(3), dx, aux)
    K.derivatives(0.0, x, volts, *args)
    m = 50000 if quick else 200000
    t0 = time.perf_counter()
    _loop_derivs(K.derivatives, x, volts, args, m)
    dps = m / (time.perf_counter() - t0)
    return {"plant_rtf": round(rtf, 1), "plant_rtf_seed": round(rtf_seed, 1), "plant_derivatives_per_s": round(dps)}


def _loop_derivs(fn, x, volts, args, m):
    for _ in range(m):
        fn(0.0, x, volts, *args)


BENCHES = {"plant": bench_plant}


def _optional(name: str, modname: str, fn: str):
    def run(quick=False):
        import importlib

        mod = importlib.import_module(modname)
        return getattr(mod, fn)(quick=quick)
    BENCHES[name] = run


_optional("controller", "autopilot.harness", "bench_controller")
_optional("stack", "gcs_bridge.bench", "bench_stack")
_optional("demo", "slung_sitl.demo", "bench_demo")
_optional("experiments", "autopilot.experiments", "bench_experiments")


def run(args) -> int:
    out: dict = {}
    names = args.only or list(BENCHES)
    for name in names:
        if name not in BENCHES:
            print(f"bench: unknown figure {name!r} (known: {', '.join(BENCHES)})", file=sys.stderr)
            return 2
        if not args.json:
            print(f"measuring {name} ...", file=sys.stderr)
        try:
            out.update(BENCHES[name](quick=args.quick))
        except (ImportError, AttributeError) as e:
            out[f"{name}_error"] = f"not available: {e}"
    if args.json:
        print(json.dumps(out))
    else:
        width = max(len(k) for k in out)
        print(f"{'figure':{width}s}  value")
        for k, v in out.items():
            print(f"{k:{width}s}  {v}")
    return 0
