"""The input shaper over the navigation target (autopilot.navigator: ``impulses``, ``pendulum_omega``,
``input_shape`` through :class:`TargetShaper`): the impulses, the staircase a step becomes, the zero at
the pendulum frequency, the re-tuning with the load mass, the pass-through of z and of ``SWING_SHAPE``
0, and when a change of shaper takes effect."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.navigator import TargetShaper, history_capacity, impulses, pendulum_omega

G, M = 9.8, 1.0


def _shaper(period=0.4, dt=0.01, kind=2):
    """A shaper whose period is ``period`` s with no load (zeta 0), at ``dt`` s a tick."""
    length = G * (period / (2.0 * math.pi)) ** 2
    return TargetShaper((0.0, 0.0, 0.0), length=length, g=G, dt=dt, kind=kind)


def _drive(sh, xs, dt=0.01, m_load=0.0, vs=None):
    """Feed the target x = xs[k] (vx = vs[k]) tick by tick; the shaped (x, vx) after each tick."""
    out = []
    for k, x in enumerate(xs):
        sh.pos[0] = x
        sh.vel[0] = 0.0 if vs is None else vs[k]
        sh.shape(dt, G, M, m_load)
        out.append((sh.ref[0], sh.ref_vel[0]))
    return np.array(out)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2])
def test_the_impulses_sum_to_one_and_space_half_a_damped_period(zeta):
    w = 5.7
    for kind, n in ((1, 2), (2, 3)):
        period, a0, a1, a2 = impulses(kind, w, zeta)
        assert period == pytest.approx(2.0 * math.pi / (w * math.sqrt(1.0 - zeta ** 2)), rel=1e-12)
        assert a0 + a1 + a2 == pytest.approx(1.0, abs=1e-15)
        assert (a2 == 0.0) == (n == 2) and min(a0, a1) > 0.0
    assert impulses(0, w, zeta)[1:] == (1.0, 0.0, 0.0)
    # undamped: ZV 1/2, 1/2; ZVD 1/4, 1/2, 1/4 exactly
    assert impulses(1, w, 0.0)[1:] == (0.5, 0.5, 0.0)
    assert impulses(2, w, 0.0)[1:] == (0.25, 0.5, 0.25)


def test_the_damped_impulses_cancel_a_damped_oscillation():
    """Each impulse's oscillation (decaying with zeta) cancels at the damped frequency: the residual
    sum_i A_i exp(zeta w t_i) exp(i w_d t_i) is 0 for ZV and ZVD (and its derivative for ZVD)."""
    w, zeta = 5.7, 0.1
    wd = w * math.sqrt(1 - zeta ** 2)
    for kind in (1, 2):
        period, *a = impulses(kind, w, zeta)
        ts = (0.0, period / 2.0, period)
        res = sum(ai * np.exp(zeta * w * t) * np.exp(1j * wd * t) for ai, t in zip(a, ts))
        assert abs(res) < 1e-12
        if kind == 2:
            assert abs(sum(ai * t * np.exp(zeta * w * t) * np.exp(1j * wd * t) for ai, t in zip(a, ts))) < 1e-12


def test_the_pendulum_frequency_is_the_cart_pendulums_and_follows_the_load():
    L = 0.3
    assert pendulum_omega(L, G, M, 0.0) == pytest.approx(math.sqrt(G / L))
    assert pendulum_omega(L, G, M, 0.617) == pytest.approx(math.sqrt(G / L * 1.617))
    assert pendulum_omega(L, G, M, -1.0) == pendulum_omega(L, G, M, 0.0)      # no negative mass
    sh = TargetShaper(length=L, g=G, dt=0.002, kind=2)
    sh.shape(0.002, G, M, 0.1)
    empty = sh.period
    sh.shape(0.002, G, M, 0.617)                 # the canister filled: the shaper re-tunes
    assert empty == pytest.approx(2 * math.pi / math.sqrt(G / L * 1.1))
    assert sh.period == pytest.approx(2 * math.pi / math.sqrt(G / L * 1.617)) and sh.period < 0.85 * empty


@pytest.mark.parametrize("kind,stairs", [(1, (0.5, 1.0)), (2, (0.25, 0.75, 1.0))])
def test_a_step_comes_out_as_the_staircase(kind, stairs):
    """A 1 m step of the target: ZV 1/2 then 1 after T/2; ZVD 1/4, 3/4 after T/2, 1 after T (T = 0.4 s,
    20 ticks of 10 ms a step); every stair flat (interpolation touches only the tick at each edge)."""
    sh = _shaper(kind=kind)
    out = _drive(sh, [1.0] * 80)[:, 0]
    t = np.arange(80) * 0.01
    edges = (0.0, 0.2, 0.4, 10.0)
    for level, lo, hi in zip(stairs + (1.0,), edges, edges[1:]):
        inside = (t > lo + 0.011) & (t < hi - 0.011)
        assert np.allclose(out[inside], level, atol=1e-9), (level, out[inside])
    assert sh.period == pytest.approx(0.4, rel=1e-12)


def test_the_shaper_removes_its_pendulum_frequency_and_passes_slow_motion():
    """A target oscillating at the pendulum frequency comes out still (the shaper's zero); a slow one
    comes out delayed by the shaper's half span (ZV T/4, ZVD T/2) with the gain cos(w T/4) (ZV) or
    cos^2(w T/4) (ZVD)."""
    dt, T = 0.002, 1.0
    t = np.arange(int(3 * T / dt)) * dt
    late = t > 1.5 * T
    for kind, delay, gain in ((1, T / 4, lambda c: c), (2, T / 2, lambda c: c * c)):
        for f in (1.0 / T, 0.1 / T):
            w = 2 * math.pi * f
            out = _drive(_shaper(period=T, dt=dt, kind=kind), np.sin(w * t), dt=dt, vs=w * np.cos(w * t))
            want = gain(math.cos(w * T / 4)) * np.sin(w * (t - delay))
            assert np.abs(out[late, 0] - want[late]).max() < 1e-6, (kind, f)
            if f == 1.0 / T:
                assert np.abs(out[late, 0]).max() < 1e-6 and np.abs(out[late, 1]).max() < 1e-6 * w


def test_off_and_z_pass_through_exactly():
    sh = TargetShaper(length=0.3, g=G, dt=0.002, kind=0)
    z = TargetShaper(length=0.3, g=G, dt=0.002, kind=2)
    for k in range(300):
        for s in (sh, z):
            s.pos[:] = (0.01 * k, -0.02 * k, 0.03 * k)
            s.vel[:] = (5.0, -10.0, 15.0)
            s.shape(0.002, G, M, 0.1)
        assert tuple(sh.ref) == tuple(sh.pos) and tuple(sh.ref_vel) == tuple(sh.vel)
        assert z.ref[2] == z.pos[2] and z.ref_vel[2] == z.vel[2]
    assert sh.period == 0.0 and z.ref[0] < z.pos[0] - 0.1          # x lags while shaped


def test_a_change_of_shaper_waits_for_a_still_history():
    """Asked for while the target moves (or just stopped), ZVD waits until the target has been still for
    the whole history, so the reference does not jump back into it; after a reset it applies at once."""
    dt = 0.01
    sh = _shaper(period=0.4, dt=dt, kind=0)
    _drive(sh, np.linspace(0.0, 1.0, 30), dt=dt)
    sh.request(2)
    out = _drive(sh, [1.0] * 10, dt=dt)[:, 0]
    assert sh.kind == 0                                      # 10 ticks still: the ring still moves
    out = np.concatenate([out, _drive(sh, [1.0] * (sh.capacity + 1), dt=dt)[:, 0]])
    assert sh.kind == 2 and np.all(out == 1.0)               # in force, and the reference never moved
    sh.request(0)
    assert sh.kind == 2
    sh.reset((5.0, 0.0, 0.0))
    assert sh.kind == 0 and tuple(sh.ref) == (5.0, 0.0, 0.0)


def test_the_ring_holds_the_longest_period():
    """Capacity: the empty-load period (the lowest frequency) in ticks, plus two; a heavier load only
    shortens the period, so the history never runs short."""
    assert history_capacity(0.3, G, 0.002) == math.ceil(2 * math.pi * math.sqrt(0.3 / G) / 0.002) + 2
    assert history_capacity(0.0, G, 0.002) == 1
    sh = TargetShaper(length=0.3, g=G, dt=0.002, kind=2)
    assert sh.vector.size > 4 * (sh.capacity - 1)


@pytest.mark.parametrize("kw,word", [({"length": -1.0}, "length"), ({"dt": 0.0}, "dt"),
                                     ({"zeta": 1.0}, "zeta"), ({"g": math.nan}, "g"), ({"kind": 3}, "kind")])
def test_bad_configuration_is_refused_by_name(kw, word):
    with pytest.raises(ValueError, match=word):
        TargetShaper(**kw)
