"""The 2-state linear extended state observer of the PD-ADRC (ERRATA §2) and its discretisation.

Continuous LESO for one channel (x2 measured, x3 the "total disturbance"):

    x2^' = x3^ + beta1 (x2 - x2^) + b0 u,     x3^' = beta2 (x2 - x2^),   beta = (2 w0, w0^2)

i.e.  z' = A z + B [u, y]  with  A = [[-beta1, 1], [-beta2, 0]],  B = [[b0, beta1], [0, beta2]].
Both eigenvalues of A are -w0.

Discretised with step Ts either by forward Euler (z+ = (I + A Ts) z + Ts B [u, y]) or exactly for a
zero-order-held input (z+ = e^{A Ts} z + A^{-1}(e^{A Ts} - I) B [u, y]). Euler's double pole sits at
1 - w0 Ts instead of e^{-w0 Ts}: unstable for w0 Ts >= 2, oscillating (negative real pole) for
w0 Ts > 1, and the equivalent continuous pole -ln(1 - w0 Ts)/Ts is already 19 % too fast at
w0 Ts = 0.3 (5 % at 0.1). :func:`euler_check` classifies w0 Ts and the observer warns.

A channel's state and discrete matrices live in a flat vector (layout ``ESO``; the PD-ADRC keeps its
four channels in its state vector): :func:`eso_step`, :func:`eso_set_b0` and :func:`eso_reset` are the
numba functions the controller's kernels call; :func:`discretise` (Python, at a new sample time or
observer bandwidth) fills the matrices; :class:`LESO` is one channel as a Python object.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math
import warnings

import numpy as np

from autopilot.layout import ESO
from physics.jit import kernel

EULER = 0
ZOH = 1

EULER_DISTORTED = 0.3   # w0 Ts above this: Euler's pole is > ~19 % off (see module doc)
EULER_UNSTABLE = 2.0    # w0 Ts at or above this: |1 - w0 Ts| >= 1


class EsoDiscretisationWarning(UserWarning):
    """Forward-Euler LESO with w0 Ts where Euler is badly distorted or unstable."""


def euler_check(w0: float, ts: float) -> str | None:
    """None (fine), "distorted" (0.3 < w0 Ts < 2) or "unstable" (w0 Ts >= 2)."""
    x = w0 * ts
    if x >= EULER_UNSTABLE:
        return "unstable"
    if x > EULER_DISTORTED:
        return "distorted"
    return None


def euler_pole_error(w0: float, ts: float) -> float:
    """Relative error of Euler's equivalent continuous pole against -w0 (inf when unstable)."""
    x = w0 * ts
    if x >= 1.0:
        return math.inf
    return -math.log(1.0 - x) / x - 1.0


def discretise(w0: float, b0: float, ts: float, method: int):
    """(Phi 2x2, Gamma 2x2) as nested tuples: z+ = Phi z + Gamma [u, y]."""
    b1, b2 = 2.0 * w0, w0 * w0
    A = np.array([[-b1, 1.0], [-b2, 0.0]])
    B = np.array([[b0, b1], [0.0, b2]])
    if method == EULER:
        Phi = np.eye(2) + A * ts
        Gam = B * ts
    elif method == ZOH:
        # A has the double eigenvalue -w0 and N = A + w0 I is nilpotent (N^2 = 0), so exactly
        # e^(A t) = e^(-w0 t) (I + N t) and Gamma = (c0 I + c1 N) B with c0 = int_0^Ts e^(-w0 s) ds,
        # c1 = int_0^Ts s e^(-w0 s) ds: the augmented-matrix expm in closed form (agrees to ~2e-13;
        # and scipy.linalg, 0.2 s of import, stays out of the start-up)
        N = A + w0 * np.eye(2)
        e = math.exp(-w0 * ts)
        Phi = e * (np.eye(2) + N * ts)
        if w0 * ts > 1e-6:
            c0 = -math.expm1(-w0 * ts) / w0
            c1 = (c0 - ts * e) / w0
        else:  # series for w0 Ts -> 0
            c0 = ts * (1.0 - w0 * ts / 2.0)
            c1 = ts * ts * (0.5 - w0 * ts / 3.0)
        Gam = (c0 * np.eye(2) + c1 * N) @ B
    else:
        raise ValueError(f"unknown discretisation {method!r} (0 Euler, 1 ZOH)")
    return tuple(map(tuple, Phi.tolist())), tuple(map(tuple, Gam.tolist()))


# ---- the numba side ---------------------------------------------------------------------------------

@kernel
def eso_step(x, o, y, u):
    """Advance the channel at ``x[o:]`` one sample with the input ``u`` that acted over it (the
    *achieved* command) and the newest measurement ``y``. The measurement enters as the mean of the
    last two samples (the best held value for a signal that ramps over the sample; feeding the newest
    sample alone biases x2^ by y' Ts/2)."""
    x2, x3 = x[o + ESO.X2], x[o + ESO.X3]
    if x[o + ESO.HAS_YP] != 0.0:
        yp = x[o + ESO.YP]
        x[o + ESO.YP] = y
        y = 0.5 * (y + yp)
    else:
        x[o + ESO.YP] = y
        x[o + ESO.HAS_YP] = 1.0
    x[o + ESO.X2] = x[o + ESO.P11] * x2 + x[o + ESO.P12] * x3 + x[o + ESO.G11] * u + x[o + ESO.G12] * y
    x[o + ESO.X3] = x[o + ESO.P21] * x2 + x[o + ESO.P22] * x3 + x[o + ESO.G21] * u + x[o + ESO.G22] * y


@kernel
def eso_set_b0(x, o, b0):
    """A new input gain ``b0`` for the channel at ``x[o:]`` (the Z channel's 1/M_tot while the canister
    fills): the input column of Gamma is linear in b0, so a valid discretisation is rescaled from the
    one it was computed with instead of recomputing the matrix exponential."""
    if b0 != x[o + ESO.B0]:
        x[o + ESO.B0] = b0
        if x[o + ESO.TS] != 0.0:
            if x[o + ESO.METHOD] == 0.0:           # Euler: Gamma = B Ts exactly
                x[o + ESO.G11] = b0 * x[o + ESO.TS]
                x[o + ESO.G21] = 0.0
            elif b0 == x[o + ESO.B0REF]:
                x[o + ESO.G11] = x[o + ESO.G11REF]
                x[o + ESO.G21] = x[o + ESO.G21REF]
            else:
                f = b0 / x[o + ESO.B0REF]
                x[o + ESO.G11] = x[o + ESO.G11REF] * f
                x[o + ESO.G21] = x[o + ESO.G21REF] * f


@kernel
def eso_reset(x, o, x2, x3):
    """Set the estimates (x2^, x3^) of the channel at ``x[o:]``; the previous measurement is x2^."""
    x[o + ESO.X2] = x2
    x[o + ESO.X3] = x3
    x[o + ESO.YP] = x2
    x[o + ESO.HAS_YP] = 1.0


class LESO:
    """One channel's observer: its values at ``vec[offset:offset + ESO.SIZE]`` (a vector of its own by
    default; the PD-ADRC passes its state vector). ``step(y, u, ts)`` advances one sample (discretising
    first when ``ts`` is new); ``w0`` (rad/s) is kept here, everything the kernels read in the vector."""

    def __init__(self, w0: float, b0: float, method: int = ZOH, vec: np.ndarray | None = None,
                 offset: int = 0):
        self.vec = np.zeros(ESO.SIZE) if vec is None else vec
        self.offset = int(offset)
        self.w0 = float(w0)
        v, o = self.vec, self.offset
        v[o + ESO.B0] = float(b0)
        v[o + ESO.METHOD] = int(method)
        v[o + ESO.TS] = 0.0
        self.euler_flag: str | None = None

    def _get(self, f: int) -> float:
        return float(self.vec[self.offset + f])

    @property
    def x2(self) -> float:
        return self._get(ESO.X2)

    @property
    def x3(self) -> float:
        return self._get(ESO.X3)

    @property
    def b0(self) -> float:
        return self._get(ESO.B0)

    @property
    def method(self) -> int:
        return int(self._get(ESO.METHOD))

    @property
    def ts(self) -> float | None:
        """s, the sample time of the discretisation (None: not discretised)."""
        t = self._get(ESO.TS)
        return t if t != 0.0 else None

    def configure(self, w0: float, b0: float, method: int) -> bool:
        """New observer constants; True if the discretisation must be recomputed (``w0`` or the
        method changed). A change of ``b0`` alone rescales the input column (:func:`eso_set_b0`)."""
        v, o = self.vec, self.offset
        if (w0, method) != (self.w0, self.method):
            self.w0 = float(w0)
            v[o + ESO.B0] = float(b0)
            v[o + ESO.METHOD] = int(method)
            v[o + ESO.TS] = 0.0
            return True
        eso_set_b0(v, o, float(b0))
        return False

    def discretise(self, ts: float) -> None:
        """Phi, Gamma for the sample time ``ts`` (s) with the present w0, b0 and method (no-op when
        already done for ``ts``); warns when forward Euler is distorted or unstable there."""
        v, o = self.vec, self.offset
        if v[o + ESO.TS] == ts:
            return
        w0, b0, m = self.w0, self.b0, self.method
        (p11, p12), (p21, p22) = (g := discretise(w0, b0, ts, m))[0]
        (g11, g12), (g21, g22) = g[1]
        v[o + ESO.P11:o + ESO.G22 + 1] = (p11, p12, p21, p22, g11, g12, g21, g22)
        v[o + ESO.B0REF], v[o + ESO.G11REF], v[o + ESO.G21REF] = b0, g11, g21
        v[o + ESO.TS] = ts
        self.euler_flag = euler_check(w0, ts) if m == EULER else None
        if self.euler_flag:
            warnings.warn(
                f"forward-Euler LESO with w0*Ts = {w0 * ts:.3g} is {self.euler_flag} "
                f"(Euler: stable only below 2, distorted above {EULER_DISTORTED}); use ADRC_DISC=1 (ZOH) "
                f"or a lower ADRC_W0_*", EsoDiscretisationWarning, stacklevel=3)

    def reset(self, x2: float, x3: float) -> None:
        eso_reset(self.vec, self.offset, float(x2), float(x3))

    def step(self, y: float, u: float, ts: float) -> None:
        self.discretise(ts)
        eso_step(self.vec, self.offset, float(y), float(u))
