"""The plant's fixed-step integrator: one step is the mode switches decided on the state at its start,
a classical RK4 step of ``physics.dynamics.derivatives``, then the hybrid events of ``physics.events``
at its end (docs/physics.md, "Integrator"). numba kernels; ``physics.plant.Plant`` is the named API.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from physics.dynamics import clamp, derivatives, rk4_plain
from physics.events import (canister_rest, cable_dist, cable_len, impulse_taut, locate_taut, record_step, snag_step,
                            snap_taut, touchdown)
from physics.geometry import rotation
from physics.jit import kernel
from physics.layout import AUX, P, X
from physics.winch import winch_mode


@kernel
def noise_index(t, sample_time):
    """Which held angular-acceleration noise sample acts at time ``t`` (s): sample k holds over
    [k T, (k + 1) T) for the sample time T (a tolerance of 1e-9 T at the boundaries)."""
    return int(math.floor(t / sample_time + 1e-9))


@kernel
def _rk4_core(t, V, dt, p, env, water, noise, xout, aux, k1, have_k1, buf, R):
    """One fixed step in place on ``xout`` (the state at ``t``).

    ``k1`` holds f(t, xout) (and ``aux`` its outputs) when ``have_k1``; on return it holds
    f(t + dt, xout) for the new state, so consecutive steps evaluate the derivatives four times,
    not six. ``buf`` is (7, X.SIZE) scratch, ``R`` (3, 3) scratch. Updates the event registers."""
    x0 = buf[4]
    k10 = buf[5]
    xe = buf[6]
    M, g = p[P.M], p[P.G]
    rigid = p[P.CABLE_ELASTIC] < 0.5
    legs = p[P.LEGS] > 0.5
    free = p[P.LOAD_FREE] > 0.5          # the load detached: no cable, no cable events
    if free:
        xout[X.TAUT] = 0.0
    vz_start = xout[X.VEL + 2]
    was_landed = xout[X.LANDED] > 0.5
    # mode switches decided on the state at the start of the step
    if not have_k1:
        derivatives(t, xout, V, p, env, water, noise, k1, aux)
    if p[P.WINCH] > 0.5:
        braked = xout[X.WBRAKE] > 0.5
        if winch_mode(xout, p, aux[AUX.TENSION] if xout[X.TAUT] > 0.5 or not rigid else 0.0, aux):
            if rigid and xout[X.TAUT] > 0.5 and not free and xout[X.WBRAKE] > 0.5 and not braked:
                rotation(xout[X.EUL], xout[X.EUL + 1], xout[X.EUL + 2], R)
                impulse_taut(xout, p, R, water)   # the line stopped: the pair's radial motion with it
            derivatives(t, xout, V, p, env, water, noise, k1, aux)
    if rigid and xout[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xout[X.TAUT] = 0.0  # the cable goes slack
        derivatives(t, xout, V, p, env, water, noise, k1, aux)
    if xout[X.LANDED] > 0.5 and (aux[AUX.LIFT] > M * g or (
            legs and aux[AUX.QFH] > p[P.MU_GND] * (M * g - aux[AUX.LIFT]))):
        xout[X.LANDED] = 0.0  # take-off: thrust (and cable) lift more than the weight (or drag it)
        derivatives(t, xout, V, p, env, water, noise, k1, aux)
    if xout[X.LREST] > 0.5 and (aux[AUX.LOADGND] <= 0.0 or aux[AUX.LOADFH] > p[P.MU_GND] * aux[AUX.LOADGND]
                              or aux[AUX.TENSION] > 0.0):
        xout[X.LREST] = 0.0
        derivatives(t, xout, V, p, env, water, noise, k1, aux)
    if not rigid or xout[X.TAUT] > 0.5:
        rk4_plain(t, xout, k1, dt, V, p, env, water, noise, xout, aux, buf)
    else:  # keep the start of the step for locating a slack -> taut event
        for i in range(X.SIZE):
            x0[i] = xout[i]
            k10[i] = k1[i]
        rk4_plain(t, x0, k10, dt, V, p, env, water, noise, xout, aux, buf)
    clamp(xout, p)
    # ---- cable events -----------------------------------------------------------------------
    d1 = cable_dist(xout, p, R) - cable_len(xout, p)     # > 0: beyond the cable's length
    if not rigid:
        xout[X.TAUT] = 1.0 if d1 > 0.0 and not free else 0.0   # (a flag only: the elastic force is continuous)
    elif xout[X.TAUT] > 0.5:
        impulse_taut(xout, p, R, water)  # constraint projection (removes integration drift)
    elif d1 > 0.0 and not free:
        # slack -> taut: the cable snaps taut, an inelastic jerk conserving the pair's momentum, at the
        # instant |d| = L inside the step; the rest of the step is on the taut branch
        d0 = cable_dist(x0, p, R) - cable_len(x0, p)
        if d0 < 0.0:
            tau = locate_taut(t, x0, k10, dt, d0, d1, V, p, env, water, noise, xe, aux,
                              buf, R)
            clamp(xe, p)
            snap_taut(t + tau, dt - tau, xe, k1, V, p, env, water, noise, xout, aux, buf, R)
        else:
            # already at |d| >= L at the start of the step (a snap exactly on the step boundary, or a
            # state set by hand): the jerk happens at the start, the whole step is taut
            for i in range(X.SIZE):
                xe[i] = x0[i]
            snap_taut(t, dt, xe, k1, V, p, env, water, noise, xout, aux, buf, R)
    # ---- quad touchdown, canister latch, yaw wrap -----------------------------------------------
    derivatives(t + dt, xout, V, p, env, water, noise, k1, aux)
    changed = touchdown(t + dt, xout, k1, p, aux, R, water, vz_start, was_landed)
    if canister_rest(xout, aux, p, dt):
        changed = True
    if p[P.SNAG_F] > 0.0 and snag_step(xout, aux, p, t + dt):   # (a snag armed: SIM_SLNG_SNAG)
        changed = True
    psi = xout[X.EUL + 2]   # wrap yaw to (-pi, pi]
    if psi > math.pi or psi <= -math.pi:
        changed = True
        xout[X.EUL + 2] = psi - 2.0 * math.pi * math.floor((psi + math.pi) / (2.0 * math.pi))
    if changed:  # otherwise k1/aux already describe the final state
        derivatives(t + dt, xout, V, p, env, water, noise, k1, aux)
    # a taut cable whose tension has turned negative goes slack now, so that every returned state
    # satisfies "taut => tension >= 0" (the next step would switch it at its start anyway: the
    # trajectory is the same)
    if rigid and xout[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xout[X.TAUT] = 0.0
        derivatives(t + dt, xout, V, p, env, water, noise, k1, aux)
    record_step(aux, xout, p, t + dt)


@kernel
def rk4_step(t, x, V, dt, p, env, water, noise, xout, aux):
    """One fixed step: mode switches at the start, RK4, then the hybrid events at the end.
    ``xout`` receives the new state, ``aux`` the outputs at it."""
    for i in range(X.SIZE):
        xout[i] = x[i]
    k1 = np.empty(X.SIZE)
    buf = np.empty((7, X.SIZE))
    R = np.empty((3, 3))
    _rk4_core(t, V, dt, p, env, water, noise, xout, aux, k1, False, buf, R)


@kernel
def rk4_steps(t, x, V, dt, n, p, env, water, noise, xout, aux):
    """``n`` steps with constant voltages (the physics steps between two control ticks)."""
    for i in range(X.SIZE):
        xout[i] = x[i]
    k1 = np.empty(X.SIZE)
    buf = np.empty((7, X.SIZE))
    R = np.empty((3, 3))
    for j in range(n):
        _rk4_core(t, V, dt, p, env, water, noise, xout, aux, k1, j > 0, buf, R)
        t += dt
    return t
