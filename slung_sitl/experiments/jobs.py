"""The experiments' runs as jobs: one ``Job`` per (scenario, controller, seed), run here or in a pool
of spawned processes (module-level function, picklable arguments), each writing its run's CSV.

A job's result is a dict: ``name``, ``ctrl``, ``seed``, ``metrics`` (see ``metrics.metrics``),
``sim_s`` (recorded sim time, s), ``wall_s`` (wall time of the run, s; timing output only) and, if the
job keeps them, ``rec`` (the arrays the figures and the noise-induced error need).
"""
from __future__ import annotations

import multiprocessing as mp
import time
from dataclasses import dataclass
from pathlib import Path

from mission.fileio import atomic_write_text
from slung_sitl.experiments.figures import PLOT_KEYS, PLOTTED
from slung_sitl.experiments.metrics import metrics
from slung_sitl.experiments.scenarios import CONTROLLERS, SCENARIOS, Scenario
from slung_sitl.experiments.simulate import simulate
from slung_sitl.experiments.tables import run_csv

@dataclass(frozen=True)
class Job:
    """One run: scenario name, controller, seed, output folder ("" for none), duration cap (s or
    None), and whether its arrays are kept in the result."""
    name: str
    ctrl: str
    seed: int
    out: str
    duration: float | None
    keep: bool

    def cost(self) -> float:
        """Relative wall cost (s of sim time, noisy runs weighted 2.5): the pool starts the longest first."""
        scn = SCENARIOS[self.name]
        d = scn.duration if self.duration is None else min(self.duration, scn.duration)
        return (d + scn.warmup) * (2.5 if scn.noise_ts > 0 else 1.0)


def run_id(name: str, ctrl: str, seed: int) -> str:
    """The run's file stem: ``<scenario>_<ctrl>`` (+ ``_s<seed>`` beyond seed 1)."""
    return f"{name}_{ctrl}" + (f"_s{seed}" if seed != 1 else "")


def jobs_for(scns: list[Scenario], out: Path, seeds: int = 1, duration: float | None = None) -> list[Job]:
    """Both controllers on every scenario, the noisy ones over seeds 1..``seeds``; arrays kept for
    every 4.3 run (the noise-induced error) and the seed-1 runs a figure draws."""
    specs = []
    for s in scns:
        for ctrl in CONTROLLERS:
            for seed in (range(1, seeds + 1) if s.noisy else (1,)):
                keep = s.group == "4.3" or (seed == 1 and s.name in PLOTTED)
                specs.append(Job(s.name, ctrl, seed, str(out), duration, keep))
    return specs


def job(spec: Job) -> dict:
    """Fly one run, score it, write ``<out>/runs/<run_id>.csv``; its result dict."""
    scn = SCENARIOS[spec.name]
    t0 = time.perf_counter()            # wall clock: timing output only
    rec = simulate(scn, spec.ctrl, spec.seed, spec.duration)
    m = metrics(scn, rec)
    if spec.out:
        atomic_write_text(Path(spec.out) / "runs" / f"{run_id(spec.name, spec.ctrl, spec.seed)}.csv", run_csv(rec))
    res = {"name": spec.name, "ctrl": spec.ctrl, "seed": spec.seed, "metrics": m,
           "sim_s": float(rec["t"][-1]) if len(rec["t"]) else 0.0, "wall_s": time.perf_counter() - t0}
    if spec.keep:
        res["rec"] = {k: rec[k] for k in PLOT_KEYS}
    return res


def run_jobs(specs: list[Job], workers: int = 1, progress=None) -> list[dict]:
    """Run jobs, in a spawn pool when ``workers`` > 1; ``progress(result, i, n)`` per finished run.
    The results come back in the order of ``specs`` whatever order they finished in."""
    n = len(specs)
    done: dict[int, dict] = {}

    def finished(i: int, r: dict) -> None:
        done[i] = r
        if progress:
            progress(r, len(done), n)

    if workers <= 1 or n <= 1:
        for i, spec in enumerate(specs):
            finished(i, job(spec))
    else:
        ctx = mp.get_context("spawn")
        order = sorted(range(n), key=lambda i: -specs[i].cost())      # longest first: both busy to the end
        with ctx.Pool(processes=workers) as pool:
            for i, r in pool.imap_unordered(_indexed_job, [(i, specs[i]) for i in order], chunksize=1):
                finished(i, r)
    return [done[i] for i in range(n)]


def _indexed_job(item: tuple[int, Job]) -> tuple[int, dict]:
    i, spec = item
    return i, job(spec)
