"""Cascade PID (thesis chapter 1, with ERRATA 11/12 and §2).

Outer: PIDx, PIDy, PIDz on desired-minus-actual with derivative on the measured velocity
(u = kp e + ki int e + kd (Vd - V) + acc ff); f = M_tot (u + g e3); U1 = |f| and (phi_d, theta_d) from
f (ERRATA §2). With the X/Y loops off (attitude mode) U1 = M_tot (g + u_z)/(c_phi c_theta) (ERRATA 11).

Inner: one PID per Euler angle, errors desired - actual, derivative on the measured Euler rate
(T_Theta omega), output torque U2..U4 (N m):  U = kp e + I - kd x1_dot  (yaw: kd (psi_rate_d - psi_dot)),
written as U = kd (r_d - x1_dot) + I with the implied rate demand r_d = (kp/kd) e (+ psi_rate_d)
limited to CTRL_RATE_RP_MAX / CTRL_RATE_Y_MAX: the same rate limit the PD-ADRC's x2d has (identical
to the plain form while the demand is inside it). The altitude loop's weight feed-forward is the
quad's weight plus the load's apparent weight (``payload_weight``: buoyancy from the canister's depth
sensor): f_z = M_q g + W_load + M_tot u_z.
Anti-windup: integrators clamped to +-IMAX and frozen while the mixer/battery could not deliver the
command in the direction the error pushes (conditional integration on the achieved command) or the
rate demand is at its limit in that direction.

:func:`step` and :func:`reset` are the numba kernels (the signature every controller shares, see
:mod:`autopilot.control.table`) over the state ``S`` (layout ``SPID``) and gains ``G`` (``GPID``);
:class:`CascadePID` holds the gains from the parameter table and read-only views of the state.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from autopilot.control.base import ControllerBase
from autopilot.control.common import (actuate, clamp, euler_rates, finish, horizontal, payload_weight,
                                      position_loop, reset_common, yaw_target, z_target)
from autopilot.layout import E, GC, GPID, LG, LS, SC, SP, SPF, SPID
from physics.geometry import wrap_pi
from physics.jit import kernel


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

    # ---- vertical: PIDz on the (virtual) altitude target
    zt, vt = z_target(S, z, has_pos, sp[SP.POS + 2], has_vel, sp[SP.VEL + 2], dt, G[GC.LEASH])
    uz = position_loop(S, G, SPID.LZ, GPID.LZ, z, vz, True, zt, True, vt, azd, dt, S[SPID.SATZ])
    g = G[GC.G]
    lim = -0.8 * g
    uz = lim if lim > uz else uz
    S[SPID.MTOT] = m_tot
    fz = G[GC.MASS] * g + payload_weight(G, est) + m_tot * uz
    if flags & SPF.THRUST:          # a pilot's throttle: the vertical force given (STABILIZE)
        fz = sp[SP.THRUST]

    # ---- horizontal / attitude set-point
    phi_d, th_d, U1 = horizontal(S, G, x, y, vx, vy, m_tot, fz, psi_d, max_tilt, sp, flags, dt)
    if flags & SPF.ATT:
        c = math.cos(phi) * math.cos(th)
        U1 = fz / (0.5 if 0.5 > c else c)

    # ---- attitude PIDs
    U2 = U3 = U4 = 0.0
    e0, e1, e2 = phi_d - phi, th_d - th, wrap_pi(psi_d - psi)
    for k in range(3):
        ek = e0 if k == 0 else (e1 if k == 1 else e2)
        kd = G[GPID.KD + k]
        rd, limited = 0.0, False
        if kd > 0.0:      # kp e + kd (rate_d - rate) = kd ((kp/kd) e + rate_d - rate), demand limited
            m = G[GPID.RMAX + k]
            r0 = G[GPID.KP + k] / kd * ek + (yaw_rate if k == 2 else 0.0)
            rd = clamp(r0, -m, m)
            # frozen only while integrating would push further into the limit (an integrator that
            # holds the output back, e.g. after a bumpless start, keeps unwinding)
            limited = ((r0 > m and ek > 0.0) or (r0 < -m and ek < 0.0)) and S[SPID.IATT + k] * ek >= 0.0
        s = S[SPID.SATATT + k]
        if not limited and not (s != 0.0 and (ek > 0.0) == (s > 0.0)):
            m = G[GPID.IMAX + k]
            S[SPID.IATT + k] = clamp(S[SPID.IATT + k] + G[GPID.KI + k] * ek * dt, -m, m)
        if kd > 0.0:
            uk = kd * (rd - (dphi if k == 0 else (dth if k == 1 else dpsi))) + S[SPID.IATT + k]
        else:
            uk = G[GPID.KP + k] * ek + S[SPID.IATT + k]
        if k == 0:
            U2 = uk
        elif k == 1:
            U3 = uk
        else:
            U4 = uk

    # ---- bumpless start: the integrators absorb the difference to the pending command
    if S[SC.HAS_PEND] != 0.0:
        t0, t1, t2, t3 = S[SC.PEND], S[SC.PEND + 1], S[SC.PEND + 2], S[SC.PEND + 3]
        for k in range(3):
            m = G[GPID.IMAX + k]
            tk = t1 if k == 0 else (t2 if k == 1 else t3)
            rk = U2 if k == 0 else (U3 if k == 1 else U4)
            S[SPID.IATT + k] = clamp(S[SPID.IATT + k] + tk - rk, -m, m)
        c = math.cos(phi) * math.cos(th)
        c = 0.5 if 0.5 > c else c
        imz = G[GPID.LZ + LG.IMAX]
        S[SPID.LZ + LS.I] = clamp(S[SPID.LZ + LS.I] + (t0 - U1) * c / S[SPID.MTOT], -imz, imz)
        U1, U2, U3, U4 = t0, t1, t2, t3
        S[SC.HAS_PEND] = 0.0

    # ---- output stage, then what could not be delivered freezes the integrators
    Ua0, Ua1, Ua2, Ua3, _, _, _, _, _, _, _, _ = actuate(S, G, U1, U2, U3, U4, vbus, dt, out)
    m1 = 1.0 if 1.0 > U1 else U1
    d0 = U1 - Ua0
    S[SPID.SATZ] = ((1.0 if d0 > 0 else -1.0) if abs(d0) > 0.01 * m1 else 0.0)
    for k in range(3):
        dk = (U2 - Ua1) if k == 0 else ((U3 - Ua2) if k == 1 else (U4 - Ua3))
        S[SPID.SATATT + k] = ((1.0 if dk > 0 else -1.0) if abs(dk) > 1e-4 else 0.0)
    finish(S, U1, U2, U3, U4, Ua0, Ua1, Ua2, Ua3, phi_d, th_d, psi_d, out)


@kernel
def reset(S, G, est, U0, has_u0, So, outer):
    """Bumpless start from ``est`` (see :func:`autopilot.control.common.reset_common`); the altitude
    loop and the attitude integrators start from zero (the first step's bumpless match sets them)."""
    reset_common(S, G, est, U0, has_u0, So, outer)
    S[SPID.LZ + LS.I] = 0.0
    S[SPID.LZ + LS.HAS_TGT] = 0.0
    for k in range(3):
        S[SPID.IATT + k] = 0.0
        S[SPID.SATATT + k] = 0.0
    S[SPID.SATZ] = 0.0


class CascadePID(ControllerBase):
    """The cascade PID's gains (from the parameter table, applied live by :meth:`configure`) and
    read-only views of its state; the control step is :func:`step`."""

    name = "PID"
    step_kernel, reset_kernel = staticmethod(step), staticmethod(reset)
    S_LAYOUT, G_LAYOUT = SPID, GPID
    _xy_keys = ("PID_P_XY", "PID_I_XY", "PID_D_XY", "PID_IMAX_XY")

    def _init_state(self) -> None:
        G = self.G
        G[GPID.LZ + LG.UMAX] = G[GPID.LZ + LG.LEASH] = 1.0

    def _configure(self) -> None:
        g, G = self.g, self.G
        G[GPID.KP:GPID.KP + 3] = (g["PID_P_ROLL"], g["PID_P_PITCH"], g["PID_P_YAW"])
        G[GPID.KI:GPID.KI + 3] = (g["PID_I_ROLL"], g["PID_I_PITCH"], g["PID_I_YAW"])
        G[GPID.KD:GPID.KD + 3] = (g["PID_D_ROLL"], g["PID_D_PITCH"], g["PID_D_YAW"])
        G[GPID.IMAX:GPID.IMAX + 3] = (g["PID_IMAX_RP"], g["PID_IMAX_RP"], g["PID_IMAX_YAW"])
        self._set_loop(GPID.LZ, g["PID_P_Z"], g["PID_I_Z"], g["PID_D_Z"], g["PID_IMAX_Z"])
        G[GPID.RMAX:GPID.RMAX + 3] = (g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_Y_MAX"])

    def linear_state(self) -> list[int]:
        return super().linear_state() + [SPID.LZ + LS.I] + list(range(SPID.IATT, SPID.IATT + 3))

    # ---- read-only views ------------------------------------------------------------------------
    @property
    def kp(self) -> tuple:
        """Attitude proportional gains (roll, pitch, yaw), N m/rad."""
        return tuple(self.G[GPID.KP:GPID.KP + 3].tolist())

    @property
    def ki(self) -> tuple:
        return tuple(self.G[GPID.KI:GPID.KI + 3].tolist())

    @property
    def kd(self) -> tuple:
        return tuple(self.G[GPID.KD:GPID.KD + 3].tolist())

    @property
    def imax(self) -> tuple:
        return tuple(self.G[GPID.IMAX:GPID.IMAX + 3].tolist())

    @property
    def i_att(self) -> tuple:
        """Attitude integrators (roll, pitch, yaw), N m."""
        return tuple(self.S[SPID.IATT:SPID.IATT + 3].tolist())

    @property
    def i_z(self) -> float:
        """Altitude integrator, m/s^2."""
        return float(self.S[SPID.LZ + LS.I])


CONTROLLER = CascadePID
