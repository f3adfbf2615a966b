"""Cascade PID (thesis chapter 1, with ERRATA 11/12 and §2).

Outer: PIDx, PIDy, PIDz on desired-minus-actual with derivative on the measured velocity
(u = kp e + ki int e + kd (Vd - V) + acc ff); f = M_tot (u + g e3); U1 = |f| and (phi_d, theta_d) from
f (ERRATA §2). With the X/Y loops off (attitude mode) U1 = M_tot (g + u_z)/(c_phi c_theta) (ERRATA 11).

Inner: one PID per Euler angle, errors desired - actual, derivative on the measured Euler rate
(T_Theta omega), output torque U2..U4 (N m):  U = kp e + I - kd x1_dot  (yaw: kd (psi_rate_d - psi_dot)).
Anti-windup: integrators clamped to +-IMAX and frozen while the mixer/battery could not deliver the
command in the direction the error pushes (conditional integration on the achieved command).
"""
from __future__ import annotations

import math

from autopilot.control.cascade import CascadeBase, z_target
from autopilot.control.common import PositionLoop, wrap_pi


class CascadePID(CascadeBase):
    name = "PID"
    _xy_keys = ("PID_P_XY", "PID_I_XY", "PID_D_XY", "PID_IMAX_XY")

    def __init__(self, frame=None, params=None, **overrides):
        self.loop_z = PositionLoop(0, 0, 0, 0, 1, 1)
        self.ztgt = [None]
        self.i_att = [0.0, 0.0, 0.0]
        self.sat_att = [0, 0, 0]
        self.sat_z = 0
        super().__init__(frame, params, **overrides)

    def _configure(self):
        g = self.g
        self.kp = (g["PID_P_ROLL"], g["PID_P_PITCH"], g["PID_P_YAW"])
        self.ki = (g["PID_I_ROLL"], g["PID_I_PITCH"], g["PID_I_YAW"])
        self.kd = (g["PID_D_ROLL"], g["PID_D_PITCH"], g["PID_D_YAW"])
        self.imax = (g["PID_IMAX_RP"], g["PID_IMAX_RP"], g["PID_IMAX_YAW"])
        lz = self.loop_z
        lz.kp, lz.ki, lz.kd, lz.imax = g["PID_P_Z"], g["PID_I_Z"], g["PID_D_Z"], g["PID_IMAX_Z"]
        lz.umax, lz.leash = g["CTRL_ACC_MAX"], g["CTRL_LEASH"]

    # ---- resets --------------------------------------------------------------------------------
    def _reset_inner(self, est):
        self.i_att = [0.0, 0.0, 0.0]
        self.sat_att = [0, 0, 0]
        self.sat_z = 0

    def _reset_z(self, est):
        self.loop_z.reset()
        self.ztgt = [None]

    def _transfer_z(self, other):
        self.ztgt = list(getattr(other, "ztgt", [None]))
        self.loop_z.reset()

    # ---- channels ------------------------------------------------------------------------------
    def _vertical(self, z, vz, zd, vzd, azd, m_tot, phi, th, dt):
        zt, vt = z_target(self.ztgt, z, zd, vzd, dt, self.g["CTRL_LEASH"])
        uz = self.loop_z.update(z, vz, zt, vt, azd, dt, self.sat_z)
        g = self.frame.g
        uz = max(uz, -0.8 * g)
        self._m_tot = m_tot
        return m_tot * (g + uz)

    def _attitude(self, phi, th, psi, dphi, dth, dpsi, phi_d, th_d, psi_d, yaw_rate, dt):
        e = (phi_d - phi, th_d - th, wrap_pi(psi_d - psi))
        rates = (-dphi, -dth, yaw_rate - dpsi)
        out = []
        for k in range(3):
            ek = e[k]
            s = self.sat_att[k]
            if not (s and (ek > 0.0) == (s > 0)):
                ik = self.i_att[k] + self.ki[k] * ek * dt
                m = self.imax[k]
                self.i_att[k] = -m if ik < -m else (m if ik > m else ik)
            out.append(self.kp[k] * ek + self.i_att[k] + self.kd[k] * rates[k])
        return out

    def _feedback(self, U, Ua, Um, phi, th):
        tol = (0.01 * max(U[0], 1.0), 1e-4, 1e-4, 1e-4)
        d = [U[i] - Ua[i] for i in range(4)]
        self.sat_z = (1 if d[0] > 0 else -1) if abs(d[0]) > tol[0] else 0
        self.sat_att = [((1 if d[i] > 0 else -1) if abs(d[i]) > tol[i] else 0) for i in (1, 2, 3)]

    def _bumpless(self, target, raw, phi, th):
        for k in range(3):
            m = self.imax[k]
            ik = self.i_att[k] + target[k + 1] - raw[k + 1]
            self.i_att[k] = -m if ik < -m else (m if ik > m else ik)
        c = max(math.cos(phi) * math.cos(th), 0.5)
        lz = self.loop_z
        iz = lz.i + (target[0] - raw[0]) * c / self._m_tot
        lz.i = -lz.imax if iz < -lz.imax else (lz.imax if iz > lz.imax else iz)
        return target
