"""One row of the onboard log: what the flight controller knows at a navigation boundary, as one flat
vector (layout :data:`LR`), written by one kernel (:func:`write_row`) wherever the boundary is seen: by
the vehicle's navigation tick (Python, :meth:`autopilot.loop.ControlLoop.log_row`) or inside a watched
run of several navigation periods (:func:`autopilot.watch.watched_ticks`), so that a row is the same
whichever way time was cut.

A row holds the plant's state and outputs (truth: what SITL logs as simulation data, and what the
canister's own sensors and the battery monitor read), the estimate, the last controller output, the
held motor voltages, the set-point, the target shaper's target and input-shaped reference, and the
active controller's type and state vector (its integrators, its observers). SI units, ENU/FLU frames,
as everywhere in the autopilot: the log's format (units, frames, ArduPilot's messages) is
``gcs_bridge.dataflash``'s.
"""
# slung-sitl: kernel source
from __future__ import annotations

import numpy as np

from autopilot.layout import E, OUT, SADRC, SH, SLQR, SP, SPID
from physics import layout as Lx
from physics.jit import kernel
from physics.dynamics import fluid_velocity
from physics.geometry import rotation
from physics.layout import layout

#: the longest controller state vector (the active controller's is copied, the rest left 0)
CS_SIZE = max(SPID.SIZE, SADRC.SIZE, SLQR.SIZE)

LR = layout(
    "LR",
    ("T", 1),              # s, simulation time of the boundary
    ("X", Lx.X.SIZE),      # the plant's state (physics.layout.X)
    ("AUX", Lx.AUX.SIZE),  # the plant's outputs there (physics.layout.AUX)
    ("E", E.SIZE),         # the estimate the controller got at the last tick (autopilot.layout.E)
    ("OUT", OUT.SIZE),     # the controller's last output (autopilot.layout.OUT)
    ("V", 4),              # V, the motor voltages held
    ("SP", SP.SIZE),       # the last tick's set-point (autopilot.layout.SP)
    ("TGT", 3), ("TGT_VEL", 3),   # m, m/s: the target shaper's speed-limited target (SH.POS, SH.VEL)
    ("REF", 3), ("REF_VEL", 3),   # m, m/s: its input-shaped reference, what the controller tracks
    ("CUR", 3),            # m/s, ENU: the water current's law at T (uniform; it acts where the water is)
    ("ACC", 3),            # m/s^2, ENU: the accelerometer's specific force rotated by the estimate's
                           #    attitude, gravity removed (what the estimator takes for the acceleration)
    ("MODE", 1),           # the last tick's mode: 0 motors off, 1 idle, 2 flying (autopilot.ticks)
    ("KIND", 1),           # CTRL_TYPE of the active controller
    ("CS", CS_SIZE),       # its state vector (SPID / SADRC / SLQR), zero-padded
)


@kernel
def write_row(rows, j, t, x, aux, est, out, V, sp, sh, S, kind, mode, p, env):
    """Row ``j`` of ``rows`` (layout :data:`LR`) from a navigation boundary's vectors (``S``: the
    active controller's state, of CTRL_TYPE ``kind``; ``mode``: the last tick's; ``p``, ``env``: the
    plant's parameter and environment vectors, for gravity and the current)."""
    r = rows[j]
    r[LR.T] = t
    for i in range(Lx.X.SIZE):
        r[LR.X + i] = x[i]
    for i in range(Lx.AUX.SIZE):
        r[LR.AUX + i] = aux[i]
    for i in range(E.SIZE):
        r[LR.E + i] = est[i]
    for i in range(OUT.SIZE):
        r[LR.OUT + i] = out[i]
    for i in range(4):
        r[LR.V + i] = V[i]
    for i in range(SP.SIZE):
        r[LR.SP + i] = sp[i]
    for i in range(3):
        r[LR.TGT + i] = sh[SH.POS + i]
        r[LR.TGT_VEL + i] = sh[SH.VEL + i]
        r[LR.REF + i] = sh[SH.REF + i]
        r[LR.REF_VEL + i] = sh[SH.REF_VEL + i]
    fluid_velocity(env, Lx.ENV.CUR, t, r[LR.CUR:LR.CUR + 3])
    R = np.empty((3, 3))
    rotation(est[E.EUL], est[E.EUL + 1], est[E.EUL + 2], R)
    for i in range(3):
        r[LR.ACC + i] = R[i, 0] * aux[Lx.AUX.SF] + R[i, 1] * aux[Lx.AUX.SF + 1] + R[i, 2] * aux[Lx.AUX.SF + 2]
    r[LR.ACC + 2] -= p[Lx.P.G]
    r[LR.MODE] = mode
    r[LR.KIND] = kind
    n = S.shape[0]
    for i in range(CS_SIZE):
        r[LR.CS + i] = S[i] if i < n else 0.0
