"""``slung-sitl experiments``: run the selected scenarios with both controllers and write the per-run
CSVs (``<out>/runs/``), the figures, the tables and the claims (``<out>``, and ``--docs`` too).

    slung-sitl experiments --out build/experiments --workers 2 [--only 4.2] [--seeds 5]
                           [--docs docs/experiments] [--duration S] [--scheduler tcp://HOST:8786]

The wall clock is read only for the progress lines and the timing output.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from mission.fileio import atomic_write_text
from slung_sitl.experiments.claims import claims_md
from slung_sitl.experiments.figures import write_figures
from slung_sitl.experiments.jobs import jobs_for, run_jobs
from slung_sitl.experiments.metrics import late_hold_rms, noise_induced
from slung_sitl.experiments.scenarios import LABEL, SCENARIOS, Scenario, select
from slung_sitl.experiments.tables import METRICS_NOTE, hold_md, metrics_csv, metrics_md, monte_carlo_md, sweep_md


def configure(p) -> None:
    p.add_argument("--out", default="build/experiments", help="output folder (default build/experiments)")
    p.add_argument("--only", action="append", metavar="NAME",
                   help="scenario or group: 4.1, 4.2, 4.3, hold, sweep-x, sweep-phi, thesis, sweep, all, "
                        "a name such as 4.2-x0.3, or a prefix ending in * (repeatable, comma-separated)")
    p.add_argument("--seeds", type=int, default=1, help="noise seeds for the 4.3 scenarios (Monte Carlo)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (spawn)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786|local",
                   help="run on this Dask cluster ('local': a Dask cluster of --workers processes here); "
                        "needs slung-sitl[dask]; results are the same whatever the cluster")
    p.add_argument("--duration", type=float, default=None, help="cap every run's duration (s of sim time)")
    p.add_argument("--docs", default=None, metavar="DIR",
                   help="also write the figures and tables there (e.g. docs/experiments)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args) -> int:
    try:
        scns = select(args.only)
    except KeyError as e:
        print(f"experiments: {e.args[0]}", file=sys.stderr)
        return 2
    if args.seeds < 1 or args.workers < 1:
        print("experiments: --seeds and --workers must be >= 1", file=sys.stderr)
        return 2
    out = Path(args.out)
    res = execute(scns, out, seeds=args.seeds, workers=args.workers, duration=args.duration,
                  docs=Path(args.docs) if args.docs else None, quiet=args.quiet, scheduler=args.scheduler)
    bad = [r for r in res["results"] if not r["metrics"]["stable"]]
    if not args.quiet:
        print(f"experiments: {len(res['results'])} runs in {res['wall_s']:.1f} s wall "
              f"({args.scheduler or str(args.workers) + ' worker' + ('s' if args.workers > 1 else '')}); "
              f"{len(bad)} unstable; "
              f"tables in {out}/metrics.md, claims in {out}/claims.md")
    return 0


def execute(scns: list[Scenario], out: Path, seeds: int = 1, workers: int = 1, duration: float | None = None,
            docs: Path | None = None, quiet: bool = False, scheduler=None) -> dict:
    """Run scenarios (both controllers; noisy ones over ``seeds`` seeds) here, in ``workers`` processes
    or on a Dask ``scheduler`` (:func:`slung_sitl.experiments.jobs.run_jobs`), write CSVs, figures,
    tables into ``out`` (and ``docs``); ``{"results": [...], "wall_s": wall time of the runs}``."""
    t0 = time.perf_counter()

    def progress(r, i, n):
        if quiet:
            return
        m = r["metrics"]
        print(f"[{i:3d}/{n}] {r['name']:<16s} {LABEL[r['ctrl']]:<7s} seed {r['seed']:<3d} "
              f"{r['sim_s']:5.1f} s sim in {r['wall_s']:5.1f} s  "
              f"{'stable' if m['stable'] else 'UNSTABLE (' + m['reason'] + ')'}   "
              f"[elapsed {time.perf_counter() - t0:6.1f} s]", flush=True)
    results = run_jobs(jobs_for(scns, out, seeds, duration), workers, progress, scheduler=scheduler, bar=not quiet)
    for r in results:
        if SCENARIOS[r["name"]].group == "hold":
            r["metrics"]["rms_h_err_late"] = late_hold_rms(r.get("rec"))
    noise_induced(results)
    for r in results:       # only seed 1 is drawn
        if r["seed"] != 1:
            r.pop("rec", None)
    wall = time.perf_counter() - t0
    for d in [out] + ([docs] if docs else []):
        write_figures(results, d)
        write_tables(results, d, seeds)
    return {"results": results, "wall_s": wall}


def write_tables(results: list[dict], dest: Path, seeds: int) -> None:
    """``metrics.csv``, ``metrics.md``, ``claims.md`` and, where the runs allow, ``monte_carlo.md``,
    ``hold.md``, ``sweep.md`` into folder ``dest``."""
    atomic_write_text(dest / "metrics.csv", metrics_csv(results))
    atomic_write_text(dest / "metrics.md", "# Metrics (seed 1)\n\n" + metrics_md(results) + METRICS_NOTE)
    mc = monte_carlo_md(results)
    if mc:
        atomic_write_text(dest / "monte_carlo.md", f"# Monte Carlo over {seeds} noise seeds: mean ± std (min..max)\n\n"
                          + mc)
    hm = hold_md(results)
    if hm:
        atomic_write_text(dest / "hold.md", "# 60 s hold over the sample point, canister in the current\n\n" + hm)
    sm = sweep_md(results)
    if sm:
        atomic_write_text(dest / "sweep.md", "# Set-point sweeps\n\n" + sm)
    atomic_write_text(dest / "claims.md", "# The thesis' claims against the metrics\n\n" + claims_md(results))
