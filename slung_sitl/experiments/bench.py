"""The experiments' speed figure for ``slung-sitl bench`` (``experiments_s``, wall s)."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from slung_sitl.experiments.cli import execute
from slung_sitl.experiments.scenarios import select


def bench_experiments(quick: bool = False) -> dict:
    """Wall time of the full experiment set (one seed, the robustness matrix with 6 seeds, 2 workers)
    into a temporary folder;
    ``quick``: the 4.2 0.1 m scenario only, 14 s."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        if quick:
            execute(select(["4.2-x0.1"]), Path(d), workers=1, duration=14.0, quiet=True)
        else:
            execute(select(["all"]), Path(d), workers=2, quiet=True, matrix_seeds=6)
        return {"experiments_s": round(time.perf_counter() - t0, 1), "experiments_quick": bool(quick)}
