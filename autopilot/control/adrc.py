"""PD-ADRC (thesis chapter 3, as corrected in ERRATA §2, 16-18) for phi, theta, psi and Z.

Per channel (x1 the coordinate, x2 = x1_dot measured; Euler rates from T_Theta omega):

    PD    x2d = k2 [(x1d - x1) + Td (x1d_dot - x2)]            (limited to the rate limits)
    LESO  x2^' = x3^ + beta1 (x2 - x2^) + b0 u,  x3^' = beta2 (x2 - x2^),  beta = (2 w0, w0^2)
    LSEF  u = (k1 (x2d - x2^) - x3^) / b0

Inputs: u = U2, U3, U4 (N m) with b0 = 1/I (123, 123, 70.4); for Z the LESO input is the vertical
force U1 c_phi c_theta with b0 = 1/M_tot (ERRATA: b0 = c_phi c_theta / M_tot with u = U1), so x3^
absorbs -g and U1 = u / (c_phi c_theta). The LESO is fed the *achieved* input: either what the mixer
and battery allowed (ADRC_ESO_IN = 0) or the output of the controller's motor model, which also has
the rotors' 44 ms lag (ADRC_ESO_IN = 1, default). X/Y: the PIDx/PIDy of Fig. 3.2 (ERRATA §2).
Discretisation: :mod:`autopilot.control.eso` (ADRC_DISC). The step is ``autopilot.control.fast.update``
(kind 1); the attributes here (``eso``, ``k1`` ...) are views of its state and gain vectors.
"""
from __future__ import annotations

import math

from autopilot.control import fast as F
from autopilot.control.cascade import CascadeBase, _Num, _Vec
from autopilot.control.eso import LESO


class _EsoView(LESO):
    """One channel's :class:`LESO` with its state and discrete matrices in the controller's state
    vector (the kernel steps it); configure/reset/step work as on a plain LESO."""

    x2 = _Num("_S", F.O_X2, base="_o")
    x3 = _Num("_S", F.O_X3, base="_o")
    y_prev = _Num("_S", F.O_YP, "o", base="_o")
    b0 = _Num("_S", F.O_B0, base="_o")
    method = _Num("_S", F.O_METHOD, "i", base="_o")
    _m = _Vec("_S", F.O_P11, 8, base="_o")

    @property
    def _ref(self):
        S, k = self._S, self._k
        return (float(S[self._o + F.O_B0REF]), float(S[F.S_ESO_REF + 2 * k]), float(S[F.S_ESO_REF + 2 * k + 1]))

    @_ref.setter
    def _ref(self, v):
        if v is not None:
            S, k = self._S, self._k
            S[self._o + F.O_B0REF], S[F.S_ESO_REF + 2 * k], S[F.S_ESO_REF + 2 * k + 1] = v

    def __init__(self, owner, k: int, w0: float, b0: float, method: int = 1):
        self._S, self._k, self._o, self._owner = owner._S, k, F.S_ESO + k * F.ESO_LEN, owner
        super().__init__(w0, b0, method)

    def configure(self, w0: float, b0: float, method: int) -> None:
        super().configure(w0, b0, method)
        if self._ts is None:
            self._owner._ready_dt = None     # matrices are recomputed before the next update


class PDADRC(CascadeBase):
    name = "ADRC"
    _kind = 1
    _xy_keys = ("ADRC_P_XY", "ADRC_I_XY", "ADRC_D_XY", "ADRC_IMAX_XY")

    k1 = _Vec("_G", F.G_K1, 4)
    k2 = _Vec("_G", F.G_K2, 4)
    td = _Vec("_G", F.G_TD, 4)
    rate_max = _Vec("_G", F.G_RMAX, 4)
    eso_in = _Num("_G", F.G_ESO_IN, "i")
    _x2d = _Vec("_S", F.S_X2D, 4, "l")
    _cc = _Num("_S", F.S_CC)
    _bz = _Num("_S", F.S_BZ)
    _uprev = _Vec("_S", F.S_UPREV, 3)
    _uz_prev = _Num("_S", F.S_UZP)

    def _init_channels(self):
        self.eso = [_EsoView(self, k, 1, 1) for k in range(4)]  # phi, theta, psi, Z
        self._cc = 1.0
        self._bz = 1.0

    def _configure(self):
        g = self.g
        m = int(g["ADRC_DISC"])
        self.k1 = (g["ADRC_K1_RP"], g["ADRC_K1_RP"], g["ADRC_K1_YAW"], g["ADRC_K1_Z"])
        self.k2 = (g["ADRC_K2_RP"], g["ADRC_K2_RP"], g["ADRC_K2_YAW"], g["ADRC_K2_Z"])
        self.td = (g["ADRC_TD_RP"], g["ADRC_TD_RP"], g["ADRC_TD_YAW"], g["ADRC_TD_Z"])
        w0 = (g["ADRC_W0_RP"], g["ADRC_W0_RP"], g["ADRC_W0_YAW"], g["ADRC_W0_Z"])
        b0 = [g["ADRC_B0_ROLL"], g["ADRC_B0_PITCH"], g["ADRC_B0_YAW"], self._b0z()]
        for k in range(4):
            self.eso[k].configure(w0[k], b0[k], m)
        self.rate_max = (g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_Y_MAX"], 1e9)
        self.eso_in = int(g["ADRC_ESO_IN"])

    def _prepare(self, dt: float) -> None:
        for es in self.eso:
            es._matrices(dt)
        self._S[F.S_TS] = dt
        self._ready_dt = dt

    def _b0z(self, m_tot=None):
        v = self.g["ADRC_B0_Z"]
        if v > 0.0:
            return v
        if m_tot is None:
            m_tot = self.frame.mass + self.g["CTRL_LOAD_MASS"]
        return 1.0 / m_tot

    # ---- resets --------------------------------------------------------------------------------
    def _reset_inner(self, est):
        phi, th, _ = est.euler.tolist()
        from autopilot.control.common import euler_rates

        rates = euler_rates(phi, th, *est.omega.tolist())
        vz = float(est.vel[2])
        x2 = (rates[0], rates[1], rates[2], vz)
        u = self._pending
        self._cc = max(math.cos(phi) * math.cos(th), 0.5)
        self._uprev = tuple(u[1:])
        self._uz_prev = u[0] * self._cc
        b0z = self._b0z(self.frame.mass + self._load_mass(est))
        self.eso[3].configure(self.eso[3].w0, b0z, self.eso[3].method)
        ins = (u[1], u[2], u[3], self._uz_prev)
        for k in range(4):
            # bumpless: x2^ = measured rate, x3^ = -b0 u_trim (refined by the bumpless first step)
            self.eso[k].reset(x2[k], -self.eso[k].b0 * ins[k])

    def _reset_z(self, est):
        self.ztgt = [None]

    def _transfer_z(self, other):
        self.ztgt = list(getattr(other, "ztgt", [None]))
