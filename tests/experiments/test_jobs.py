"""slung_sitl.experiments.jobs: where the runs go does not change their numbers. A Monte Carlo (a noisy
scenario over seeds) and a sweep slice give the same results, bit for bit and in the same order, run
here one by one and on a local Dask cluster of two worker processes."""
from __future__ import annotations

import numpy as np
import pytest

from slung_sitl.experiments.jobs import Job, run_jobs

distributed = pytest.importorskip("distributed")


def _specs(tmp_path, sub: str) -> list[Job]:
    out = str(tmp_path / sub)
    specs = [Job("4.3-ts0.1", ctrl, seed, out, 2.0, True) for ctrl in ("PID", "ADRC") for seed in (1, 2, 3)]
    specs += [Job(name, "ADRC", 1, out, 2.0, False) for name in ("sweep-x-0.25", "sweep-phi-0.1")]
    return specs


def _same(a: dict, b: dict) -> None:
    assert (a["name"], a["ctrl"], a["seed"]) == (b["name"], b["ctrl"], b["seed"])
    assert repr(a["metrics"]) == repr(b["metrics"])          # every metric, nan included, bit for bit
    assert a["sim_s"] == b["sim_s"]
    assert (a.get("rec") is None) == (b.get("rec") is None)
    for k, v in (a.get("rec") or {}).items():
        a_, b_ = np.asarray(v), np.asarray(b["rec"][k])
        numeric = a_.dtype.kind in "fc" and b_.dtype.kind in "fc"
        assert np.array_equal(a_, b_, equal_nan=numeric), k       # strings (e.g. events) compared as they are


def test_a_dask_cluster_of_two_workers_gives_the_same_results(tmp_path):
    here = run_jobs(_specs(tmp_path, "here"), workers=1, bar=False)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        seen = []
        there = run_jobs(_specs(tmp_path, "dask"), scheduler=cluster.scheduler_address, bar=False,
                         progress=lambda r, i, n: seen.append((i, n)))
        workers = {w for w in cluster.scheduler.workers}
    finally:
        cluster.close()
    assert len(workers) == 2
    assert [i for i, _ in seen] == list(range(1, len(here) + 1)) and {n for _, n in seen} == {len(here)}
    assert len(there) == len(here)
    for a, b in zip(here, there):
        _same(a, b)
    # the seeds differ from each other (the comparison above is not between identical runs)
    assert repr(here[0]["metrics"]) != repr(here[1]["metrics"])
    # and each run wrote its CSV where it was told, with the same content
    for f in (tmp_path / "here" / "runs").iterdir():
        assert (tmp_path / "dask" / "runs" / f.name).read_text() == f.read_text()
