"""PD-ADRC (thesis chapter 3, as corrected in ERRATA §2, 16-18) for phi, theta, psi and Z.

Per channel (x1 the coordinate, x2 = x1_dot measured; Euler rates from T_Theta omega):

    PD    x2d = k2 [(x1d - x1) + Td (x1d_dot - x2)] + VFF x1d_dot   (limited to the rate limits)
    LESO  x2^' = x3^ + beta1 (x2 - x2^) + b0 u,  x3^' = beta2 (x2 - x2^),  beta = (2 w0, w0^2)
    LSEF  u = (k1 (x2d - x2^) - x3^) / b0

The reference-rate feed-forward VFF x1d_dot (ADRC_VFF, default 1: the climb rate of the altitude
reference, the yaw rate) and, in Z, the reference acceleration added to u0 make a moving reference
followed without the lag k2 alone leaves (x1d_dot/k2). Inputs: u = U2, U3, U4 (N m) with b0 = 1/I (123, 123, 70.4); for Z the LESO input is the vertical
force U1 c_phi c_theta with b0 = 1/M_tot (ERRATA: b0 = c_phi c_theta / M_tot with u = U1), so x3^
absorbs -g and U1 = u / (c_phi c_theta). The LESO is fed the *achieved* input: either what the mixer
and battery allowed (ADRC_ESO_IN = 0) or the output of the controller's motor model, which also has
the rotors' 44 ms lag (ADRC_ESO_IN = 1, default). X/Y: the PIDx/PIDy of Fig. 3.2 (ERRATA §2).
Discretisation: :mod:`autopilot.control.eso` (ADRC_DISC), done in Python by :meth:`PDADRC.prepare`.

:func:`step` and :func:`reset` are the numba kernels (the signature every controller shares, see
:mod:`autopilot.control.table`) over the state ``S`` (layout ``SADRC``) and gains ``G`` (``GADRC``);
:class:`PDADRC` holds the gains, discretises the observers and offers read-only views.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from autopilot.control.base import ControllerBase
from autopilot.control.common import (actuate, clamp, euler_rates, finish, horizontal, reset_common,
                                      yaw_target, z_target)
from autopilot.control.eso import LESO, eso_reset, eso_set_b0, eso_step
from autopilot.layout import ESO, E, GADRC, GC, SADRC, SC, SP, SPF
from physics.geometry import wrap_pi
from physics.jit import kernel

_EZ = SADRC.ESO + 3 * ESO.SIZE      # the Z channel's observer


@kernel
def _x2d(S, G, k, e, de, rate_d):
    """Channel k's PD with the reference-rate feed-forward: the (rate-limited) demand
    x2d = k2 (e + Td de) + VFF rate_d (``rate_d``: the reference's own rate, climb rate or yaw rate)."""
    m = G[GADRC.RMAX + k]
    x2d = clamp(G[GADRC.K2 + k] * (e + G[GADRC.TD + k] * de) + G[GADRC.VFF] * rate_d, -m, m)
    S[SADRC.X2D + k] = x2d
    return x2d


@kernel
def b0z(G, mass, has_mass):
    """The Z channel's b0: ADRC_B0_Z if set, else 1/M_tot with the hanging ``mass`` (kg) if
    ``has_mass``, else the assumed load (CTRL_LOAD_MASS)."""
    m_tot = G[GC.MASS] + (mass if has_mass != 0.0 else G[GC.LOAD_MASS])
    b0 = G[GADRC.B0Z]
    if not (b0 > 0.0):
        b0 = 1.0 / m_tot
    return b0


@kernel
def step(S, G, est, sp, flags, dt, out):
    """One control step: estimate ``est`` (layout E), set-point ``sp`` (SP) with ``flags`` (SPF),
    period ``dt`` (s) -> ``out`` (OUT: voltages, U, desired attitude)."""
    x, y, z = est[E.POS], est[E.POS + 1], est[E.POS + 2]
    vx, vy, vz = est[E.VEL], est[E.VEL + 1], est[E.VEL + 2]
    phi, th, psi = est[E.EUL], est[E.EUL + 1], est[E.EUL + 2]
    p, q, r = est[E.OMG], est[E.OMG + 1], est[E.OMG + 2]
    m_tot = G[GC.MASS] + (est[E.MASS] if est[E.HAS_MASS] != 0.0 else G[GC.LOAD_MASS])
    vbus = est[E.VBUS]
    dphi, dth, dpsi = euler_rates(phi, th, p, q, r)
    max_tilt = sp[SP.TILT] if flags & SPF.TILT else G[GC.MAX_TILT]
    psi_d, yaw_rate = yaw_target(S, psi, sp, flags, dt)
    has_pos, has_vel, has_acc = (flags & SPF.POS) != 0, (flags & SPF.VEL) != 0, (flags & SPF.ACC) != 0
    azd = sp[SP.ACC + 2] if has_acc else 0.0

    # ---- vertical: the Z LESO on the vertical force, b0 = 1/M_tot
    b0 = b0z(G, est[E.MASS], est[E.HAS_MASS])
    eso_set_b0(S, _EZ, b0)
    S[SADRC.BZ] = b0
    cc = math.cos(phi) * math.cos(th)
    cc = 0.5 if 0.5 > cc else cc
    S[SADRC.CC] = cc
    eso_step(S, _EZ, vz, S[SADRC.UZP])
    zt, vt = z_target(S, z, has_pos, sp[SP.POS + 2], has_vel, sp[SP.VEL + 2], dt, G[GC.LEASH])
    x2d = _x2d(S, G, 3, zt - z, vt - vz, vt)
    u0 = G[GADRC.K1 + 3] * (x2d - S[_EZ + ESO.X2]) + azd
    fz = (u0 - S[_EZ + ESO.X3]) / b0
    fz = 0.0 if 0.0 > fz else fz    # max(fz, 0.0)
    if flags & SPF.THRUST:          # a pilot's throttle: the vertical force given (STABILIZE)
        fz = sp[SP.THRUST]

    # ---- horizontal / attitude set-point; U1 from the vertical force and the tilt
    phi_d, th_d, _ = horizontal(S, G, x, y, vx, vy, m_tot, fz, psi_d, max_tilt, sp, flags, dt)
    U1 = fz / cc

    # ---- attitude channels
    U2 = U3 = U4 = 0.0
    e0, e1, e2 = phi_d - phi, th_d - th, wrap_pi(psi_d - psi)
    for k in range(3):
        o = SADRC.ESO + k * ESO.SIZE
        x2k = dphi if k == 0 else (dth if k == 1 else dpsi)
        ek = e0 if k == 0 else (e1 if k == 1 else e2)
        dek = -dphi if k == 0 else (-dth if k == 1 else yaw_rate - dpsi)
        eso_step(S, o, x2k, S[SADRC.UPREV + k])
        x2d = _x2d(S, G, k, ek, dek, yaw_rate if k == 2 else 0.0)
        uk = (G[GADRC.K1 + k] * (x2d - S[o + ESO.X2]) - S[o + ESO.X3]) / S[o + ESO.B0]
        if k == 0:
            U2 = uk
        elif k == 1:
            U3 = uk
        else:
            U4 = uk

    # ---- bumpless start: the observers' x3^ absorb the difference to the pending command
    if S[SC.HAS_PEND] != 0.0:
        t0, t1, t2, t3 = S[SC.PEND], S[SC.PEND + 1], S[SC.PEND + 2], S[SC.PEND + 3]
        for k in range(3):
            o = SADRC.ESO + k * ESO.SIZE
            tk = t1 if k == 0 else (t2 if k == 1 else t3)
            S[o + ESO.X3] = G[GADRC.K1 + k] * (S[SADRC.X2D + k] - S[o + ESO.X2]) - S[o + ESO.B0] * tk
        S[_EZ + ESO.X3] = G[GADRC.K1 + 3] * (S[SADRC.X2D + 3] - S[_EZ + ESO.X2]) - S[_EZ + ESO.B0] * t0 * cc
        S[SADRC.UPREV], S[SADRC.UPREV + 1], S[SADRC.UPREV + 2] = t1, t2, t3
        S[SADRC.UZP] = t0 * cc
        U1, U2, U3, U4 = t0, t1, t2, t3
        S[SC.HAS_PEND] = 0.0

    # ---- output stage, then the LESOs' next input: what was achieved
    Ua0, Ua1, Ua2, Ua3, Ub0, Ub1, Ub2, Ub3, Uc0, Uc1, Uc2, Uc3 = actuate(S, G, U1, U2, U3, U4, vbus, dt, out)
    if G[GADRC.ESO_IN] == 1.0:      # the motor model's mean over the sample
        s0, s1, s2, s3 = 0.5 * (Ub0 + Uc0), 0.5 * (Ub1 + Uc1), 0.5 * (Ub2 + Uc2), 0.5 * (Ub3 + Uc3)
    else:
        s0, s1, s2, s3 = Ua0, Ua1, Ua2, Ua3
    S[SADRC.UPREV], S[SADRC.UPREV + 1], S[SADRC.UPREV + 2] = s1, s2, s3
    S[SADRC.UZP] = s0 * S[SADRC.CC]
    finish(S, U1, U2, U3, U4, Ua0, Ua1, Ua2, Ua3, phi_d, th_d, psi_d, out)


@kernel
def reset(S, G, est, U0, has_u0, So, outer):
    """Bumpless start from ``est`` (see :func:`autopilot.control.common.reset_common`): each observer
    starts at the measured rate with x3^ = -b0 u of the pending command (the first step's bumpless
    match refines it); the Z channel's b0 follows the estimate's mass."""
    reset_common(S, G, est, U0, has_u0, So, outer)
    phi, th = est[E.EUL], est[E.EUL + 1]
    r0, r1, r2 = euler_rates(phi, th, est[E.OMG], est[E.OMG + 1], est[E.OMG + 2])
    vz = est[E.VEL + 2]
    u0, u1, u2, u3 = S[SC.PEND], S[SC.PEND + 1], S[SC.PEND + 2], S[SC.PEND + 3]
    cc = math.cos(phi) * math.cos(th)
    cc = 0.5 if 0.5 > cc else cc
    S[SADRC.CC] = cc
    S[SADRC.UPREV], S[SADRC.UPREV + 1], S[SADRC.UPREV + 2] = u1, u2, u3
    S[SADRC.UZP] = u0 * S[SADRC.CC]
    eso_set_b0(S, _EZ, b0z(G, est[E.MASS], est[E.HAS_MASS]))
    uz = S[SADRC.UZP]
    for k in range(4):
        o = SADRC.ESO + k * ESO.SIZE
        x2 = r0 if k == 0 else (r1 if k == 1 else (r2 if k == 2 else vz))
        uk = u1 if k == 0 else (u2 if k == 1 else (u3 if k == 2 else uz))
        eso_reset(S, o, x2, -S[o + ESO.B0] * uk)


class PDADRC(ControllerBase):
    """The PD-ADRC's gains (from the parameter table, applied live by :meth:`configure`), its four
    observers (:attr:`eso`: phi, theta, psi, Z; views into the state vector, discretised by
    :meth:`prepare`) and read-only views; the control step is :func:`step`."""

    name = "ADRC"
    step_kernel, reset_kernel = staticmethod(step), staticmethod(reset)
    S_LAYOUT, G_LAYOUT = SADRC, GADRC
    _xy_keys = ("ADRC_P_XY", "ADRC_I_XY", "ADRC_D_XY", "ADRC_IMAX_XY")

    def _init_state(self) -> None:
        self.eso = [LESO(1.0, 1.0, 1, self.S, SADRC.ESO + k * ESO.SIZE) for k in range(4)]
        self.S[SADRC.CC] = 1.0
        self.S[SADRC.BZ] = 1.0

    def _configure(self) -> None:
        g, G = self.g, self.G
        m = int(g["ADRC_DISC"])
        G[GADRC.K1:GADRC.K1 + 4] = (g["ADRC_K1_RP"], g["ADRC_K1_RP"], g["ADRC_K1_YAW"], g["ADRC_K1_Z"])
        G[GADRC.K2:GADRC.K2 + 4] = (g["ADRC_K2_RP"], g["ADRC_K2_RP"], g["ADRC_K2_YAW"], g["ADRC_K2_Z"])
        G[GADRC.TD:GADRC.TD + 4] = (g["ADRC_TD_RP"], g["ADRC_TD_RP"], g["ADRC_TD_YAW"], g["ADRC_TD_Z"])
        G[GADRC.B0Z] = g["ADRC_B0_Z"]
        w0 = (g["ADRC_W0_RP"], g["ADRC_W0_RP"], g["ADRC_W0_YAW"], g["ADRC_W0_Z"])
        b0 = (g["ADRC_B0_ROLL"], g["ADRC_B0_PITCH"], g["ADRC_B0_YAW"], b0z(G, 0.0, 0.0))   # assumed load
        for k in range(4):
            if self.eso[k].configure(w0[k], b0[k], m):
                self.S[SC.PREP_DT] = 0.0      # discretised again before the next step
        G[GADRC.RMAX:GADRC.RMAX + 4] = (g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_Y_MAX"], 1e9)
        G[GADRC.ESO_IN] = int(g["ADRC_ESO_IN"])
        G[GADRC.VFF] = g["ADRC_VFF"]

    def linear_state(self) -> list[int]:
        eso = [SADRC.ESO + k * ESO.SIZE + f for k in range(4) for f in (ESO.X2, ESO.X3, ESO.YP)]
        return super().linear_state() + eso + list(range(SADRC.UPREV, SADRC.UPREV + 3)) + [SADRC.UZP]

    def prepare(self, dt: float) -> None:
        """Discretise the observers for the control period ``dt`` (s) with their present b0."""
        for es in self.eso:
            es.discretise(dt)
        self.S[SADRC.TS] = dt
        super().prepare(dt)

    # ---- read-only views ------------------------------------------------------------------------
    @property
    def k1(self) -> tuple:
        """Inner gains (phi, theta, psi, Z), 1/s."""
        return tuple(self.G[GADRC.K1:GADRC.K1 + 4].tolist())

    @property
    def k2(self) -> tuple:
        return tuple(self.G[GADRC.K2:GADRC.K2 + 4].tolist())

    @property
    def td(self) -> tuple:
        return tuple(self.G[GADRC.TD:GADRC.TD + 4].tolist())

    @property
    def rate_max(self) -> tuple:
        return tuple(self.G[GADRC.RMAX:GADRC.RMAX + 4].tolist())

    @property
    def rate_demands(self) -> tuple:
        """The PDs' last x2d (phi, theta, psi rates in rad/s, Z in m/s)."""
        return tuple(self.S[SADRC.X2D:SADRC.X2D + 4].tolist())


CONTROLLER = PDADRC
