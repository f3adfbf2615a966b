"""LQR (``CTRL_TYPE`` 2): linear-quadratic state feedback designed on the linearised slung-load model
at hover, a third baseline next to the cascade PID and the PD-ADRC.

Design model (small angles, heading frame, calm air, taut cable, load of mass m = LQR_LOAD_MASS on a
cable of length L attached r_pen below the CM; T = m g the tension, U1 = (M_q + m) g): per horizontal
axis (x with pitch theta; y is its mirror with -phi)

    M_q X''   = U1 theta + T a/L                      (a: load offset from the attachment point)
    I theta'' = U_m - T r_pen (a/L + theta)           (the cable's restoring torque, ERRATA 5)
    a''       = -T a/(m L) - X'' + r_pen theta''
    U_m'      = (u - U_m)/tau_m                       (the rotors' lag, 44 ms at hover)

with the state (X - X_d, X' - X_d', theta - theta_ff, theta', a, a', U_m, int(X - X_d)); Z:
(Z - Z_d, Z' - Z_d', the achieved vertical acceleration, its integral) with the commanded vertical
acceleration as input (U1 = (M_q g + W_load + M_tot a_z)/(c_phi c_theta), the weight feed-forward of
the other controllers); yaw: (psi - psi_d, psi' - psi_d', U4_m, integral). Each is discretised
(zero-order hold at the control period) and its gain solved by python-control's ``dlqr`` with
diagonal weights (``LQR_*``; the swing weight applies to a and a'/2). The achieved U_m comes from the
controller's motor model (common), the load offset and rate from the estimate (``LREL``/``LVREL``: the
canister's GPS/IMU against the quad's; zero when not reported), theta_ff = the reference acceleration
/ g (feed-forward). The position error is limited to ``CTRL_LEASH`` and the velocity error to
``2 CTRL_LEASH``/s so that a far set-point does not ask for an extreme tilt; attitude mode (thesis 4.1:
X/Y off) keeps only the attitude, rate and U_m terms. Integrators are clamped to +-``LQR_IMAX``.

:func:`step` / :func:`reset` are the numba kernels (the signature of :mod:`autopilot.control.table`);
:class:`LQRController` solves the gains (``prepare``) and holds them.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from autopilot.control.base import ControllerBase
from autopilot.control.common import (actuate, clamp, euler_rates, finish, limit_tilt, mixer_forward,
                                      payload_weight, reset_common, yaw_target, z_target)
from autopilot.layout import E, GC, GLQR, LS, SC, SLQR, SP, SPF
from physics.geometry import wrap_pi
from physics.jit import kernel

N_H = 8       # horizontal axis states
N_V = 4       # Z and yaw states
REDESIGN_REL = 0.02   # the model's cable length follows the line once it differs by more than 2 %


@kernel
def _virtual(S, s, x, has_xd, xd, has_vd, vd, dt, leash):
    """Position target of one horizontal axis: ``xd``, or (velocity mode) a virtual target at
    ``S[s + LS.TGT]`` integrating ``vd`` within ``leash`` of ``x``."""
    if has_xd:
        S[s + LS.HAS_TGT] = 0.0
        return xd
    if S[s + LS.HAS_TGT] == 0.0:
        S[s + LS.TGT] = x
        S[s + LS.HAS_TGT] = 1.0
    t = S[s + LS.TGT] + (vd if has_vd else 0.0) * dt
    t = clamp(t, x - leash, x + leash)
    S[s + LS.TGT] = t
    return t


@kernel
def _dot(G, o, s0, s1, s2, s3, s4, s5, s6, s7):
    return (G[o] * s0 + G[o + 1] * s1 + G[o + 2] * s2 + G[o + 3] * s3 + G[o + 4] * s4 + G[o + 5] * s5
            + G[o + 6] * s6 + G[o + 7] * s7)


@kernel
def step(S, G, est, sp, flags, dt, out):
    """One control step (see the module doc): estimate ``est`` (E), set-point ``sp`` (SP) with
    ``flags`` (SPF), period ``dt`` (s) -> ``out`` (OUT)."""
    x, y, z = est[E.POS], est[E.POS + 1], est[E.POS + 2]
    vx, vy, vz = est[E.VEL], est[E.VEL + 1], est[E.VEL + 2]
    phi, th, psi = est[E.EUL], est[E.EUL + 1], est[E.EUL + 2]
    dphi, dth, dpsi = euler_rates(phi, th, est[E.OMG], est[E.OMG + 1], est[E.OMG + 2])
    m_tot = G[GC.MASS] + (est[E.MASS] if est[E.HAS_MASS] != 0.0 else G[GC.LOAD_MASS])
    g = G[GC.G]
    w_load = payload_weight(G, est)
    psi_d, yaw_rate = yaw_target(S, psi, sp, flags, dt)
    has_pos, has_vel, has_acc = (flags & SPF.POS) != 0, (flags & SPF.VEL) != 0, (flags & SPF.ACC) != 0
    att = (flags & SPF.ATT) != 0
    leash = G[GC.LEASH]
    # achieved U of the motor model
    o1, o2, o3, o4 = S[SC.OM], S[SC.OM + 1], S[SC.OM + 2], S[SC.OM + 3]
    Um0, Um1, Um2, Um3 = mixer_forward(G, o1 * o1, o2 * o2, o3 * o3, o4 * o4)
    cc = math.cos(phi) * math.cos(th)
    cc = 0.5 if 0.5 > cc else cc

    # ---- Z: commanded vertical acceleration
    zt, vt = z_target(S, z, has_pos, sp[SP.POS + 2], has_vel, sp[SP.VEL + 2], dt, leash)
    ez = clamp(z - zt, -leash, leash)
    evz = vz - vt
    am = (Um0 * cc - G[GC.MASS] * g - w_load) / m_tot
    iz = S[SLQR.IZ]
    az = -(G[GLQR.KZ] * ez + G[GLQR.KZ + 1] * evz + G[GLQR.KZ + 2] * am + G[GLQR.KZ + 3] * iz)
    if has_acc:
        az += sp[SP.ACC + 2]
    fz = G[GC.MASS] * g + w_load + m_tot * az
    fz = 0.0 if 0.0 > fz else fz
    if flags & SPF.THRUST:          # a pilot's throttle: the vertical force given (STABILIZE)
        fz = sp[SP.THRUST]
    U1 = fz / cc

    # ---- horizontal, in the heading frame
    c, s = math.cos(psi), math.sin(psi)
    if att:
        phi_d, th_d = limit_tilt(sp[SP.ATT], sp[SP.ATT + 1], G[GC.MAX_TILT] if not (flags & SPF.TILT) else sp[SP.TILT])
        ex = evx = ix = a = da = 0.0
        ey = evy = iy = b = db = 0.0
        thr, phr = th_d, -phi_d
    else:
        xd = _virtual(S, SC.LX, x, has_pos, sp[SP.POS], has_vel, sp[SP.VEL], dt, leash)
        yd = _virtual(S, SC.LY, y, has_pos, sp[SP.POS + 1], has_vel, sp[SP.VEL + 1], dt, leash)
        vxd = sp[SP.VEL] if has_vel else 0.0
        vyd = sp[SP.VEL + 1] if has_vel else 0.0
        axd = sp[SP.ACC] if has_acc else 0.0
        ayd = sp[SP.ACC + 1] if has_acc else 0.0
        exw, eyw = x - xd, y - yd
        evxw, evyw = vx - vxd, vy - vyd
        ex, ey = clamp(c * exw + s * eyw, -leash, leash), clamp(-s * exw + c * eyw, -leash, leash)
        evx = clamp(c * evxw + s * evyw, -2 * leash, 2 * leash)
        evy = clamp(-s * evxw + c * evyw, -2 * leash, 2 * leash)
        ixw, iyw = S[SLQR.IX], S[SLQR.IY]
        ix, iy = c * ixw + s * iyw, -s * ixw + c * iyw
        if est[E.HAS_LREL] != 0.0:
            lx, ly, lvx, lvy = est[E.LREL], est[E.LREL + 1], est[E.LVREL], est[E.LVREL + 1]
        else:
            lx = ly = lvx = lvy = 0.0
        a, b = c * lx + s * ly, -s * lx + c * ly
        da, db = c * lvx + s * lvy, -s * lvx + c * lvy
        thr = (c * axd + s * ayd) / g
        phr = (-s * axd + c * ayd) / g          # -phi's reference
        phi_d, th_d = -phr, thr
    # pitch (x axis) and roll (y axis, its mirror with -phi, -U2)
    U3 = -_dot(G, GLQR.KH, ex, evx, th - thr, dth, a, da, Um2, ix)
    U2 = _dot(G, GLQR.KH, ey, evy, -phi - phr, -dphi, b, db, -Um1, iy)

    # ---- yaw
    epsi = wrap_pi(psi - psi_d)
    U4 = -(G[GLQR.KPSI] * epsi + G[GLQR.KPSI + 1] * (dpsi - yaw_rate) + G[GLQR.KPSI + 2] * Um3
           + G[GLQR.KPSI + 3] * S[SLQR.IPSI])

    # ---- bumpless start: the integrators take what makes the output equal the pending command
    if S[SC.HAS_PEND] != 0.0:
        t0, t1, t2, t3 = S[SC.PEND], S[SC.PEND + 1], S[SC.PEND + 2], S[SC.PEND + 3]
        ki = G[GLQR.KH + 7]
        if ki != 0.0 and not att:
            dix = -(t2 - U3) / ki                      # heading frame
            diy = (t1 - U2) / ki
            S[SLQR.IX] += c * dix - s * diy
            S[SLQR.IY] += s * dix + c * diy
        if G[GLQR.KZ + 3] != 0.0:
            S[SLQR.IZ] += -((t0 * cc - fz) / m_tot) / G[GLQR.KZ + 3]
        if G[GLQR.KPSI + 3] != 0.0:
            S[SLQR.IPSI] += -(t3 - U4) / G[GLQR.KPSI + 3]
        U1, U2, U3, U4 = t0, t1, t2, t3
        S[SC.HAS_PEND] = 0.0
    else:
        m = G[GLQR.IMAX]
        if not att:
            S[SLQR.IX] = clamp(S[SLQR.IX] + (x - (S[SC.LX + LS.TGT] if not has_pos else sp[SP.POS])) * dt, -m, m)
            S[SLQR.IY] = clamp(S[SLQR.IY] + (y - (S[SC.LY + LS.TGT] if not has_pos else sp[SP.POS + 1])) * dt, -m, m)
        S[SLQR.IZ] = clamp(S[SLQR.IZ] + ez * dt, -m, m)
        S[SLQR.IPSI] = clamp(S[SLQR.IPSI] + epsi * dt, -m, m)

    Ua0, Ua1, Ua2, Ua3, _, _, _, _, _, _, _, _ = actuate(S, G, U1, U2, U3, U4, est[E.VBUS], dt, out)
    finish(S, U1, U2, U3, U4, Ua0, Ua1, Ua2, Ua3, phi_d, th_d, psi_d, out)


@kernel
def reset(S, G, est, U0, has_u0, So, outer):
    """Bumpless start (:func:`autopilot.control.common.reset_common`); integrators from zero (the first
    step's bumpless match sets them)."""
    reset_common(S, G, est, U0, has_u0, So, outer)
    S[SLQR.IX] = S[SLQR.IY] = S[SLQR.IZ] = S[SLQR.IPSI] = 0.0


def _zoh(A: np.ndarray, B: np.ndarray, dt: float):
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E_ = expm(M * dt)
    return E_[:n, :n], E_[:n, n:]


def _dlqr(A, B, Q, R):
    # python-control is imported here, not at the top: ~0.4 s of import that the emulator's start-up
    # does not need unless the LQR is prepared (the first step it flies)
    import control
    K, _, _ = control.dlqr(A, B, Q, R)
    return np.asarray(K).reshape(-1)


class LQRController(ControllerBase):
    """The LQR's weights (parameter table, live), its gains solved at :meth:`prepare` for the control
    period (python-control ``dlqr`` on the zero-order-hold model of the module doc)."""

    name = "LQR"
    step_kernel, reset_kernel = staticmethod(step), staticmethod(reset)
    S_LAYOUT, G_LAYOUT = SLQR, GLQR
    TUNED = ("LQR_Q_POS", "LQR_Q_VEL", "LQR_Q_ANG", "LQR_Q_SWING", "LQR_Q_INT", "LQR_R_TORQUE",
             "LQR_Q_Z", "LQR_Q_VZ", "LQR_Q_IZ", "LQR_Q_YAW", "LQR_Q_IYAW")

    def _init_state(self) -> None:
        self.line_length = float(self.frame.cable_length)   # m, the design model's L

    def _configure(self) -> None:
        self.G[GLQR.IMAX] = self.g["LQR_IMAX"]
        self.S[SC.PREP_DT] = 0.0           # solved again for the period before the next step

    def set_line_length(self, length: float) -> None:
        """The design model at the present line (a winch's): once ``length`` differs from the model's by
        more than :data:`REDESIGN_REL`, the gains are solved again at it before the next step (the loop's
        prepare; about 190 re-designs from 0.25 to 10 m). Designed at 0.25 m, the loop is unstable on 2-10 m
        of line (docs/control.md, "On a winch's line")."""
        if math.isfinite(length) and length > 0.0 and abs(length - self.line_length) > REDESIGN_REL * self.line_length:
            self.line_length = float(length)
            self.S[SC.PREP_DT] = 0.0

    def design(self, dt: float) -> dict:
        """{"h", "z", "yaw"}: the gain rows (see the module doc) for the period ``dt`` (s)."""
        g, fr = self.g, self.frame
        m = g["LQR_LOAD_MASS"]
        Mq, grav, L, r = fr.mass, fr.g, self.line_length, fr.r_pen
        tau = fr.motor_time_constant(fr.hover_speed(Mq + m))
        U1, T, I = (Mq + m) * grav, m * grav, fr.iyy
        # horizontal: s = (e, e', th, th', a, a', Um, i)
        A = np.zeros((N_H, N_H))
        A[0, 1] = 1.0
        A[1, 2], A[1, 4] = U1 / Mq, T / (L * Mq)                              # X''
        A[2, 3] = 1.0
        A[3, 2], A[3, 4], A[3, 6] = -T * r / I, -T * r / (L * I), 1.0 / I      # theta''
        A[4, 5] = 1.0
        A[5] = -A[1] + r * A[3]                                               # a'' = -X'' + r theta'' ...
        A[5, 4] += -T / (m * L)                                               # ... - T a/(m L)
        A[6, 6] = -1.0 / tau
        A[7, 0] = 1.0
        B = np.zeros((N_H, 1))
        B[6, 0] = 1.0 / tau
        qs = g["LQR_Q_SWING"]
        Q = np.diag([g["LQR_Q_POS"], g["LQR_Q_VEL"], g["LQR_Q_ANG"], 0.01 * g["LQR_Q_ANG"], qs, 0.25 * qs, 0.0,
                     g["LQR_Q_INT"]])
        kh = _dlqr(*_zoh(A, B, dt), Q, np.array([[g["LQR_R_TORQUE"]]]))
        # Z: s = (e, e', a_m, i), input a_cmd
        Az = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, -1 / tau, 0], [1, 0, 0, 0]], dtype=float)
        Bz = np.array([[0], [0], [1 / tau], [0]], dtype=float)
        kz = _dlqr(*_zoh(Az, Bz, dt), np.diag([g["LQR_Q_Z"], g["LQR_Q_VZ"], 0.0, g["LQR_Q_IZ"]]), np.array([[1.0]]))
        # yaw: s = (e, e', U4m, i)
        Ay = np.array([[0, 1, 0, 0], [0, 0, 1 / fr.izz, 0], [0, 0, -1 / tau, 0], [1, 0, 0, 0]], dtype=float)
        ky = _dlqr(*_zoh(Ay, Bz, dt), np.diag([g["LQR_Q_YAW"], 0.01 * g["LQR_Q_YAW"], 0.0, g["LQR_Q_IYAW"]]),
                   np.array([[g["LQR_R_TORQUE"]]]))
        return {"h": kh, "z": kz, "yaw": ky}

    def prepare(self, dt: float) -> None:
        k = self.design(dt)
        G = self.G
        G[GLQR.KH:GLQR.KH + N_H] = k["h"]
        G[GLQR.KZ:GLQR.KZ + N_V] = k["z"]
        G[GLQR.KPSI:GLQR.KPSI + N_V] = k["yaw"]
        super().prepare(dt)

    def linear_state(self) -> list[int]:
        # (not the common position-loop integrators: the LQR has its own)
        return (list(range(SC.OM, SC.OM + 4)) + list(range(SC.OMP, SC.OMP + 4))
                + [SLQR.IX, SLQR.IY, SLQR.IZ, SLQR.IPSI])

    @property
    def gains_h(self) -> tuple:
        """The horizontal axes' gain row (solved at prepare)."""
        return tuple(self.G[GLQR.KH:GLQR.KH + N_H].tolist())


CONTROLLER = LQRController
