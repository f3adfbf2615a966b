"""The landing's descent, one step per navigation tick: the downward rangefinder's reading and what a LAND
does to the target shaper with it (descend at LAND_SPEED_HIGH above LAND_ALT_LOW, LAND_SPEED below; pull the
target back over the landing point; keep the target within reach below the vehicle).

numba kernels on the shaper's and the estimate's vectors (:data:`autopilot.layout.SH`, :data:`E`), so that
the one step runs wherever a navigation boundary is: in the Python navigation tick
(:meth:`autopilot.flight.FlightPhases.step`) and inside a watched run of several periods
(:func:`autopilot.watch.watched_ticks`).
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from autopilot.layout import E, SH
from physics.jit import kernel

RANGEFINDER_MAX = 20.0        # m, downward rangefinder range
LAND_XY_GAIN = 0.1            # per navigation tick: the landing target's pull back to its x/y
LAND_TARGET_LEAD = 1.0        # m, the landing target stays at most this far below the vehicle


@kernel
def range_down(quad_z, ground_z, phi, theta):
    """The downward rangefinder (m): the quad's height ``quad_z`` above the surface below it
    (``ground_z``: ground or water), tilt-corrected; nan out of range."""
    h = (quad_z - ground_z) / max(0.3, math.cos(phi) * math.cos(theta))
    return h if 0.0 <= h <= RANGEFINDER_MAX else math.nan


@kernel
def land_step(sh, est, h, low, v_high, v_low, has_xy, x, y):
    """One navigation tick of a landing: the shaper ``sh`` descends at ``v_high`` (m/s) while the
    rangefinder ``h`` (m, nan: no reading) is above ``low`` (LAND_ALT_LOW), else at ``v_low``; its target
    is pulled back towards (``x``, ``y``) (``has_xy`` 0: where it is), its horizontal speed zeroed, and
    kept at most LAND_TARGET_LEAD below the estimate ``est``."""
    v = v_high if (not math.isnan(h) and h > low) else v_low
    sh[SH.VGOAL] = 0.0
    sh[SH.VGOAL + 1] = 0.0
    sh[SH.VGOAL + 2] = -v
    sh[SH.MODE] = 1.0
    if has_xy == 0.0:
        x, y = sh[SH.POS], sh[SH.POS + 1]
    sh[SH.POS] += (x - sh[SH.POS]) * LAND_XY_GAIN
    sh[SH.POS + 1] += (y - sh[SH.POS + 1]) * LAND_XY_GAIN
    sh[SH.VEL] = 0.0
    sh[SH.VEL + 1] = 0.0
    lowest = est[E.POS + 2] - LAND_TARGET_LEAD
    if sh[SH.POS + 2] < lowest:
        sh[SH.POS + 2] = lowest
