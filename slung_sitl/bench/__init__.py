"""``slung-sitl bench [--json] [--only NAME ...]``: the speed figures of docs/performance.md, all measured here.

One module per figure group: :mod:`slung_sitl.bench.plant`, :mod:`~slung_sitl.bench.controller`,
:mod:`~slung_sitl.bench.stack`, :mod:`~slung_sitl.bench.demo`, :mod:`~slung_sitl.bench.realtime` (CPU
per real-time vehicle) and :mod:`~slung_sitl.bench.fleet` (vehicles holding real time); the
experiments figure is provided by the experiments package. A speed figure of the stack, demo,
real-time and fleet groups is the median of >= 3 runs of >= 10 s of wall time (``_min``/``_max``
beside it; ``--quick``: one short run). Each figure is measured in this process on this machine (numba compile
time excluded: every kernel is run once before timing). The JSON object has one key per figure; a
figure whose module cannot be loaded is reported as ``NAME_error: "not available: ..."``.
"""
from __future__ import annotations

import importlib
import json
import sys

# figure group -> (module, function(quick) -> dict). Loaded by module path when measured, so that a
# missing group (or one whose package is not there yet) is reported instead of breaking the others.
FIGURES: dict[str, tuple[str, str]] = {
    "plant": ("slung_sitl.bench.plant", "bench_plant"),
    "controller": ("slung_sitl.bench.controller", "bench_controller"),
    "stack": ("slung_sitl.bench.stack", "bench_stack"),
    "demo": ("slung_sitl.bench.demo", "bench_demo"),
    "kit": ("slung_sitl.testing.bench", "bench_kit"),
    "realtime": ("slung_sitl.bench.realtime", "bench_realtime"),
    "realtime_fence": ("slung_sitl.bench.realtime", "bench_realtime_fence"),
    "fleet": ("slung_sitl.bench.fleet", "bench_fleet"),
    "experiments": ("slung_sitl.experiments.bench", "bench_experiments"),
}


def configure(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--only", action="append", metavar="NAME",
                   help=f"measure only these figures ({', '.join(FIGURES)})")
    p.add_argument("--quick", action="store_true", help="shorter runs (less precise)")


def measure(name: str, quick: bool = False) -> dict:
    """The figures of group ``name``; ImportError/AttributeError if its module or function is missing."""
    modname, fn = FIGURES[name]
    return getattr(importlib.import_module(modname), fn)(quick=quick)


def run(args) -> int:
    out: dict = {}
    names = args.only or list(FIGURES)
    for name in names:
        if name not in FIGURES:
            print(f"bench: unknown figure {name!r} (known: {', '.join(FIGURES)})", file=sys.stderr)
            return 2
    for name in names:
        if not args.json:
            print(f"measuring {name} ...", file=sys.stderr)
        try:
            out.update(measure(name, quick=args.quick))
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
