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
"""
from __future__ import annotations

import math
import warnings

import numpy as np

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


class LESO:
    """One channel's observer, scalar state (``x2``, ``x3``). ``step(y, u, ts)`` advances one sample
    with the input ``u`` that acted over it (the *achieved* command) and the newest measurement y."""

    __slots__ = ("w0", "b0", "method", "x2", "x3", "_ts", "_m", "_ref", "euler_flag", "y_prev")

    def __init__(self, w0: float, b0: float, method: int = ZOH):
        self.w0, self.b0, self.method = float(w0), float(b0), int(method)
        self.x2 = 0.0
        self.x3 = 0.0
        self.y_prev = None
        self._ts = None
        self._m = None
        self._ref = None
        self.euler_flag: str | None = None

    def configure(self, w0: float, b0: float, method: int) -> None:
        """New observer constants. A change of ``b0`` alone (the Z channel's 1/M_tot while the
        canister fills) only rescales the input column of Gamma (it is linear in b0) instead of
        recomputing the matrix exponential."""
        if (w0, method) != (self.w0, self.method):
            self.w0, self.b0, self.method = float(w0), float(b0), int(method)
            self._ts = None
        elif b0 != self.b0:
            self.b0 = float(b0)
            if self._ts is not None:
                self._rescale()

    def _rescale(self) -> None:
        p11, p12, p21, p22, g11, g12, g21, g22 = self._m
        if self.method == EULER:
            g11, g21 = self.b0 * self._ts, 0.0           # Gamma = B Ts exactly
        else:
            b0r, g11r, g21r = self._ref
            if self.b0 == b0r:
                g11, g21 = g11r, g21r
            else:
                f = self.b0 / b0r
                g11, g21 = g11r * f, g21r * f
        self._m = (p11, p12, p21, p22, g11, g12, g21, g22)

    def _matrices(self, ts: float):
        if self._ts != ts:
            (p11, p12), (p21, p22) = (g := discretise(self.w0, self.b0, ts, self.method))[0]
            (g11, g12), (g21, g22) = g[1]
            self._m = (p11, p12, p21, p22, g11, g12, g21, g22)
            self._ref = (self.b0, g11, g21)
            self._ts = ts
            self.euler_flag = euler_check(self.w0, ts) if self.method == EULER else None
            if self.euler_flag:
                warnings.warn(
                    f"forward-Euler LESO with w0*Ts = {self.w0 * ts:.3g} is {self.euler_flag} "
                    f"(Euler: stable only below 2, distorted above {EULER_DISTORTED}); use ADRC_DISC=1 (ZOH) "
                    f"or a lower ADRC_W0_*", EsoDiscretisationWarning, stacklevel=3)
        return self._m

    def reset(self, x2: float, x3: float) -> None:
        self.x2, self.x3 = float(x2), float(x3)
        self.y_prev = self.x2

    def step(self, y: float, u: float, ts: float) -> None:
        """The measurement enters as the mean of the last two samples (the best held value for a
        signal that ramps over the sample; feeding the newest sample alone biases x2^ by y' Ts/2)."""
        p11, p12, p21, p22, g11, g12, g21, g22 = self._matrices(ts)
        x2, x3 = self.x2, self.x3
        yp = self.y_prev
        self.y_prev = y
        if yp is not None:
            y = 0.5 * (y + yp)
        self.x2 = p11 * x2 + p12 * x3 + g11 * u + g12 * y
        self.x3 = p21 * x2 + p22 * x3 + g21 * u + g22 * y
