"""Suite-wide fixtures."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def _numba_kernels_ready():
    """Compile (or load) every numba kernel before the first test, so that no real-time test (a
    vehicle paced against the wall clock, a GCS waiting for answers) stalls on a first compile."""
    from slung_sitl.warmup import warm_up

    warm_up()
