"""The winch: the drum that pays the cable out and reels it in (its speed loop and ends, the set-point,
brake and stall decided at each step's start) and the long line's own air drag. numba kernels called by
``physics.dynamics.derivatives`` and the step of ``physics.integrator`` (docs/physics.md, "The winch");
the cable's length l(t) is the state ``X.LEN`` (``X.LDOT`` its rate), the command ``P.WINCH_CMD``
(:meth:`physics.plant.Plant.winch`).
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from physics.jit import kernel
from physics.layout import AUX, P, X

# the brake engages when the drum's set-point is zero and the line slower than this, m/s
BRAKE_V = 1e-3


@kernel(inline="always")
def winch_accel(wset, L, ldot, tau, lmin, lmax):
    """d2L/dt2 of the winch's drum: its speed loop, a first-order lag of time constant ``tau`` towards the
    set-point ``wset`` (m/s, payout positive; already within the rate limit and zero while stalled), which
    near the ends of the cable becomes a critically damped approach, (lmax - L)/(4 tau) paying out and
    -(L - lmin)/(4 tau) reeling in (tau L_ddot + L_dot + (L - end)/(4 tau) = 0: no overshoot), so the
    drum never pays out past ``lmax`` nor reels in past ``lmin``."""
    u = wset
    if u > 0.0:
        u = min(u, (lmax - L) / (4.0 * tau))
    elif u < 0.0:
        u = max(u, (lmin - L) / (4.0 * tau))
    return (u - ldot) / tau


@kernel(inline="always")
def cable_air_drag(cda, rpen, R, q, vq, w, xl, vl, wind, zs):
    """Half the cable's cross-flow air drag (N, world), the share of each end (the canister's and the
    attachment's: a uniform load on a straight line): ``cda`` = 1/2 rho_air C_d d per metre, the air's
    velocity normal to the line relative to its middle (the mean of both ends' velocities), over the
    line's dry length (its part above the water surface ``zs`` under the canister)."""
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    pr, qr, rr = w
    sB2 = -rpen
    a0, a1, a2 = q[0] + R02 * sB2, q[1] + R12 * sB2, q[2] + R22 * sB2
    d0, d1, d2 = xl[0] - a0, xl[1] - a1, xl[2] - a2
    dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if dist < 1e-9:
        return 0.0, 0.0, 0.0
    n0, n1, n2 = d0 / dist, d1 / dist, d2 / dist
    wxs0, wxs1 = qr * sB2, -pr * sB2      # w x s_B (body)
    u0 = wind[0] - 0.5 * (vq[0] + R00 * wxs0 + R01 * wxs1 + vl[0])
    u1 = wind[1] - 0.5 * (vq[1] + R10 * wxs0 + R11 * wxs1 + vl[1])
    u2 = wind[2] - 0.5 * (vq[2] + R20 * wxs0 + R21 * wxs1 + vl[2])
    un = u0 * n0 + u1 * n1 + u2 * n2
    u0 -= un * n0
    u1 -= un * n1
    u2 -= un * n2
    dry = dist
    if xl[2] < zs:     # the line enters the water: its wet part feels no air
        dry = 0.0 if a2 <= zs else dist * (a2 - zs) / (a2 - xl[2])
    k = 0.5 * cda * dry * math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    return k * u0, k * u1, k * u2


@kernel(inline="always")
def winch_mode(x, p, tension, aux):
    """The winch's drum at the start of a step (``tension``: the cable's there): its set-point ``X.WSET`` is
    the command (``P.WINCH_CMD``; NaN is 0) within the rate limit, zero at the drum's ends (closer than
    4 tau BRAKE_V, where their approach, :func:`winch_accel`, is slower than BRAKE_V) and once the
    motor has stalled (reeling in against more than ``P.WINCH_FMAX``: ``AUX.WSTALL``, latched until the
    command is no longer a reel-in or is changed, :meth:`physics.plant.Plant.winch`); the brake engages once
    the set-point is zero and the line slower than BRAKE_V (the line then stops: L_dot = 0) and releases
    when it is not. Returns whether the state changed."""
    cmd = p[P.WINCH_CMD]
    vmax = p[P.WINCH_VMAX]
    if not (cmd == cmd):
        cmd = 0.0
    cmd = min(max(cmd, -vmax), vmax)
    L = x[X.LEN]
    near = 4.0 * p[P.WINCH_TAU] * BRAKE_V     # within this of an end the approach is slower than BRAKE_V
    if cmd > 0.0 and L >= p[P.WINCH_LMAX] - near:
        cmd = 0.0
    elif cmd < 0.0 and L <= p[P.WINCH_LMIN] + near:
        cmd = 0.0
    if cmd < 0.0:   # the stall latches: the drum stays stopped until the command is no longer that reel-in
        if aux[AUX.WSTALL] < 0.5 and tension > p[P.WINCH_FMAX]:
            aux[AUX.WSTALL] = 1.0
        if aux[AUX.WSTALL] > 0.5:
            cmd = 0.0
    else:
        aux[AUX.WSTALL] = 0.0
    changed = cmd != x[X.WSET]
    x[X.WSET] = cmd
    if cmd == 0.0:
        if x[X.WBRAKE] < 0.5 and abs(x[X.LDOT]) < BRAKE_V:
            x[X.WBRAKE] = 1.0
            x[X.LDOT] = 0.0
            changed = True
    elif x[X.WBRAKE] > 0.5:
        x[X.WBRAKE] = 0.0
        changed = True
    return changed
