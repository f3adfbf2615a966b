"""The experiments' runs as jobs: one ``Job`` per (scenario, controller, seed), run here, in a pool
of spawned processes or on a Dask cluster (module-level function, picklable arguments), each writing
its run's CSV.

Where the jobs run (:func:`run_jobs`): ``scheduler=None`` (the default, no Dask needed) in this
process or ``workers`` local processes; ``scheduler="tcp://HOST:8786"`` (or a
``distributed.Client``) on that Dask cluster, whose workers must have slung-sitl installed (and, for
the CSVs, see the same ``out`` folder); ``scheduler="local"`` on a Dask cluster of ``workers``
processes started here. A run's numbers depend only on its spec (scenario, controller, seed): the
results are the same, bit for bit, whatever the scheduler and the number of workers, and come back
in the order of the specs. A progress bar (tqdm, on stderr) appears once a set of runs has taken
more than ``BAR_DELAY_S``.

A job's result is a dict: ``name``, ``ctrl``, ``seed``, ``metrics`` (see ``metrics.metrics``),
``sim_s`` (recorded sim time, s), ``wall_s`` (wall time of the run, s; timing output only) and, if the
job keeps them, ``rec`` (the arrays the figures and the noise-induced error need).
"""
from __future__ import annotations

import multiprocessing as mp
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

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


BAR_DELAY_S = 3.0      # the progress bar shows once a set of runs has taken this long (wall s)


def run_jobs(specs: list[Job], workers: int = 1, progress=None, scheduler=None, bar: bool = True) -> list[dict]:
    """Run jobs here, in a spawn pool when ``workers`` > 1, or on a Dask ``scheduler`` (see the
    module doc); ``progress(result, i, n)`` per finished run, and a progress bar unless ``bar`` is
    False. The results come back in the order of ``specs`` whatever order they finished in."""
    n = len(specs)
    done: dict[int, dict] = {}
    meter = tqdm(total=n, unit="run", delay=BAR_DELAY_S, file=sys.stderr, disable=not bar or n == 0,
                 dynamic_ncols=True, leave=False)

    def finished(i: int, r: dict) -> None:
        done[i] = r
        meter.update(1)
        if progress:
            with tqdm.external_write_mode():     # lines printed by ``progress`` go above the bar
                progress(r, len(done), n)

    order = sorted(range(n), key=lambda i: -specs[i].cost())      # longest first: all busy to the end
    try:
        if scheduler is not None:
            _run_dask(specs, order, scheduler, workers, finished)
        elif workers <= 1 or n <= 1:
            for i, spec in enumerate(specs):
                finished(i, job(spec))
        else:
            ctx = mp.get_context("spawn")
            with ctx.Pool(processes=workers) as pool:
                for i, r in pool.imap_unordered(_indexed_job, [(i, specs[i]) for i in order], chunksize=1):
                    finished(i, r)
    finally:
        meter.close()
    return [done[i] for i in range(n)]


def _run_dask(specs: list[Job], order: list[int], scheduler, workers: int, finished) -> None:
    """The jobs on a Dask cluster: ``scheduler`` an address (``tcp://HOST:8786``), ``"local"`` (a
    cluster of ``workers`` processes here, one thread each) or a ``distributed.Client``."""
    # optional dependency, imported only when a Dask scheduler is asked for (pip install slung-sitl[dask])
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise RuntimeError("a Dask scheduler needs the 'distributed' package: "
                           "pip install 'slung-sitl[dask]'") from e
    own = []
    if isinstance(scheduler, Client):
        client = scheduler
    elif scheduler == "local":
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        own += [client, cluster]
    else:
        client = Client(str(scheduler), timeout=30)
        own.append(client)
    try:
        futures = [client.submit(_indexed_job, (i, specs[i]), pure=False, priority=len(order) - k,
                                 key=f"slung-sitl-job-{i}-{run_id(specs[i].name, specs[i].ctrl, specs[i].seed)}-{id(specs)}")
                   for k, i in enumerate(order)]
        for fut in as_completed(futures):
            i, r = fut.result()
            finished(i, r)
    finally:
        for o in own:
            o.close()


def _indexed_job(item: tuple[int, Job]) -> tuple[int, dict]:
    i, spec = item
    return i, job(spec)
