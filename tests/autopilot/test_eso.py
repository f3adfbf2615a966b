"""The LESO: convergence on a known plant, discretisations, the Euler warning."""
import math
import warnings

import numpy as np
import pytest

from autopilot.control.eso import (EULER, ZOH, LESO, EsoDiscretisationWarning, discretise, euler_check,
                                   euler_pole_error)


def _run(method, w0, ts, T=1.0, b0=123.0, b=100.0, d=-7.0):
    """Double integrator x2' = d + b u (true b != b0) with a known input; returns errors."""
    eso = LESO(w0, b0, method)
    x2 = 0.0
    n = int(round(T / ts))
    e2 = e3 = None
    sub = 20
    for k in range(n):
        u = 0.05 * math.sin(3.0 * k * ts)
        for _ in range(sub):          # "continuous" plant, input held over the sample
            x2 += ts / sub * (d + b * u)
        eso.step(x2, u, ts)
        x3_true = d + (b - b0) * u   # the total disturbance the ESO should find
        e2, e3 = eso.x2 - x2, eso.x3 - x3_true
    return e2, e3, eso


@pytest.mark.parametrize("method", [EULER, ZOH])
def test_eso_converges_on_double_integrator_with_constant_disturbance(method):
    # known plant (b = b0), constant disturbance -7 rad/s^2: x3^ -> -7, x2^ -> x2
    e2, e3, _ = _run(method, w0=60.0, ts=0.002, T=1.0, b=123.0)
    # ZOH is exact up to the held measurement; Euler (w0 Ts = 0.12) lags a ramping x2 by O(Ts)
    assert abs(e2) < (1e-3 if method == ZOH else 1e-2)          # rad/s
    assert abs(e3) < 0.05          # rad/s^2
    # wrong b0 (b = 100): the mismatch (b - b0) u is part of the total disturbance and tracked
    e2, e3, _ = _run(method, w0=60.0, ts=0.002, T=1.0, b=100.0)
    assert abs(e2) < 0.02 and abs(e3) < 1.0


def test_eso_fails_to_track_without_bandwidth():
    # the same check is able to fail: a far too slow observer has not converged after 1 s
    _, e3, _ = _run(ZOH, w0=1.0, ts=0.002, T=1.0)
    assert abs(e3) > 2.0


def test_euler_and_zoh_agree_at_small_w0_ts():
    a = _run(EULER, 20.0, 0.001, T=0.5)[2]
    b = _run(ZOH, 20.0, 0.001, T=0.5)[2]
    assert a.x2 == pytest.approx(b.x2, rel=2e-3)
    assert a.x3 == pytest.approx(b.x3, rel=0.02, abs=0.05)


def test_zoh_matrices_match_closed_form():
    w0, ts = 80.0, 0.002
    Phi, _ = discretise(w0, 123.0, ts, ZOH)
    e = math.exp(-w0 * ts)
    ref = e * np.array([[1 - w0 * ts, ts], [-w0 ** 2 * ts, 1 + w0 * ts]])
    assert np.allclose(Phi, ref, rtol=1e-10)
    assert np.allclose(np.linalg.eigvals(np.array(discretise(w0, 1, ts, EULER)[0])), 1 - w0 * ts)


def test_euler_bounds_and_warning():
    assert euler_check(50, 0.002) is None
    assert euler_check(200, 0.002) == "distorted"
    assert euler_check(1200, 0.002) == "unstable"
    assert euler_pole_error(150, 0.002) == pytest.approx(-math.log(0.7) / 0.3 - 1)   # ~19 %
    eso = LESO(300.0, 123.0, EULER)
    with pytest.warns(EsoDiscretisationWarning, match="distorted"):
        eso.step(0.0, 0.0, 0.002)
    assert eso.euler_flag == "distorted"
    eso = LESO(1500.0, 123.0, EULER)
    with pytest.warns(EsoDiscretisationWarning, match="unstable"):
        eso.step(0.0, 0.0, 0.002)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        z = LESO(1500.0, 123.0, ZOH)
        z.step(0.0, 0.0, 0.002)        # ZOH is exact: no warning, stays bounded
        assert z.euler_flag is None


def test_euler_unstable_diverges_zoh_does_not():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EsoDiscretisationWarning)
        e = _run(EULER, 1100.0, 0.002, T=0.2)[2]
    z = _run(ZOH, 1100.0, 0.002, T=0.2)[2]
    assert not (abs(e.x3) < 1e6)
    assert abs(z.x3) < 100
